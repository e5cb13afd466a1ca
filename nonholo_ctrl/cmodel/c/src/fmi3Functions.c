/* FMI 3.0 Co-Simulation: a thin adapter from the fmi3 API onto the shared layer (cosim.c).
 * Built as a shared object the functions carry no prefix; define FMI3_FUNCTION_PREFIX (and not
 * FMI3_OVERRIDE_FUNCTION_PREFIX) to prefix them for static linking. */
#include <stdio.h>
#include <string.h>

#include "cosim.h"

#if defined(FMI3_FUNCTION_PREFIX) && !defined(FMI3_OVERRIDE_FUNCTION_PREFIX)
#define FMI3_ACTUAL_FUNCTION_PREFIX FMI3_FUNCTION_PREFIX
#endif
#include "fmi3Functions.h"

#define M ((Instance *)instance)
#define LIVE() NH_REQUIRE_LIVE(M, fmi3Error)
#define NEED(ptr, what) NH_REQUIRE_POINTER(M, ptr, what, fmi3Error)
#define UNSUPPORTED(fn) NH_UNSUPPORTED(M, #fn, fmi3Status, fmi3Error)

/* A getter or setter of a type this FMU has no variables of: Error naming the value reference (n > 0). */
static fmi3Status wrong_type(fmi3Instance instance, const char *fn, const fmi3ValueReference vr[], size_t n,
                             const void *values) {
    char what[200];
    LIVE();
    if (cs_check_arrays(M, fn, vr, n, values) != NH_OK) return fmi3Error;
    if (n == 0) return fmi3OK;
    snprintf(what, sizeof what, "value reference %u is not a variable of this type (this FMU has Float64, Int32 "
             "and Boolean variables only)", vr[0]);
    return (fmi3Status)cs_refuse(M, fn, what);
}

static void emit3(const Instance *m, Status status, const char *category, const char *message) {
    ((fmi3LogMessageCallback)m->callback)(m->env, (fmi3Status)status, category, message);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    (void)nCategories;
    (void)categories;
    LIVE();
    M->logging_on = loggingOn;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    if (logMessage != NULL) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "Co-Simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath;
    (void)visible;
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    (void)earlyReturnAllowed;
    if (eventModeUsed) {
        if (logMessage != NULL) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "no event mode");
        return NULL;
    }
    return cs_instantiate(instanceName, instantiationToken, loggingOn, emit3, (void (*)(void))logMessage,
                          instanceEnvironment);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage,
                                               fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    if (logMessage != NULL) logMessage(instanceEnvironment, fmi3Error, "logStatusError", "Co-Simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { cs_free(M); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    LIVE();
    return (fmi3Status)cs_enter_initialization(M, startTime);
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) { LIVE(); return (fmi3Status)cs_exit_initialization(M); }
fmi3Status fmi3EnterEventMode(fmi3Instance instance) { UNSUPPORTED(fmi3EnterEventMode); }
fmi3Status fmi3Terminate(fmi3Instance instance) { LIVE(); return (fmi3Status)cs_terminate(M); }
fmi3Status fmi3Reset(fmi3Instance instance) { LIVE(); return (fmi3Status)cs_reset(M); }

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    LIVE();
    if (nValues != nValueReferences) UNSUPPORTED(fmi3GetFloat64 with arrays);
    return (fmi3Status)cs_get(M, "fmi3GetFloat64", T_REAL, valueReferences, nValueReferences, values);
}
fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    LIVE();
    if (nValues != nValueReferences) UNSUPPORTED(fmi3SetFloat64 with arrays);
    return (fmi3Status)cs_set(M, "fmi3SetFloat64", T_REAL, valueReferences, nValueReferences, values);
}
fmi3Status fmi3GetFloat32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float32 values[], size_t nValues) {
    (void)valueReferences;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3GetFloat32", valueReferences, nValueReferences, values);
}
fmi3Status fmi3SetFloat32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float32 values[], size_t nValues) {
    (void)valueReferences;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3SetFloat32", valueReferences, nValueReferences, values);
}

fmi3Status fmi3GetInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Int8 values[], size_t nValues) {
    (void)valueReferences;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3GetInt8", valueReferences, nValueReferences, values);
}
fmi3Status fmi3SetInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Int8 values[], size_t nValues) {
    (void)valueReferences;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3SetInt8", valueReferences, nValueReferences, values);
}

fmi3Status fmi3GetUInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3UInt8 values[], size_t nValues) {
    (void)valueReferences;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3GetUInt8", valueReferences, nValueReferences, values);
}
fmi3Status fmi3SetUInt8(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3UInt8 values[], size_t nValues) {
    (void)valueReferences;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3SetUInt8", valueReferences, nValueReferences, values);
}

fmi3Status fmi3GetInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Int16 values[], size_t nValues) {
    (void)valueReferences;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3GetInt16", valueReferences, nValueReferences, values);
}
fmi3Status fmi3SetInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Int16 values[], size_t nValues) {
    (void)valueReferences;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3SetInt16", valueReferences, nValueReferences, values);
}

fmi3Status fmi3GetUInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3UInt16 values[], size_t nValues) {
    (void)valueReferences;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3GetUInt16", valueReferences, nValueReferences, values);
}
fmi3Status fmi3SetUInt16(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3UInt16 values[], size_t nValues) {
    (void)valueReferences;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3SetUInt16", valueReferences, nValueReferences, values);
}

/* Int32 and Boolean variables are stored as doubles: read and written one value at a time through cs_get / cs_set,
 * converted by a store / load function of the FMI type. */
static void store_int32(void *a, size_t i, double d) { ((fmi3Int32 *)a)[i] = (fmi3Int32)d; }
static void store_boolean(void *a, size_t i, double d) { ((fmi3Boolean *)a)[i] = d != 0.0; }
static double load_int32(const void *a, size_t i) { return (double)((const fmi3Int32 *)a)[i]; }
static double load_boolean(const void *a, size_t i) { return ((const fmi3Boolean *)a)[i] ? 1.0 : 0.0; }

static fmi3Status get_each(fmi3Instance instance, const char *fn, int type, const fmi3ValueReference vr[], size_t n,
                           size_t nValues, void *values, void (*store)(void *, size_t, double)) {
    size_t i;
    double d;
    LIVE();
    if (nValues != n) return (fmi3Status)cs_refuse(M, fn, "arrays are not supported (nValues != nValueReferences)");
    if (cs_check_arrays(M, fn, vr, n, values) != NH_OK) return fmi3Error;
    for (i = 0; i < n; i++) {
        Status st = cs_get(M, fn, type, &vr[i], 1, &d);
        if (st != NH_OK) return (fmi3Status)st;
        store(values, i, d);
    }
    return fmi3OK;
}

static fmi3Status set_each(fmi3Instance instance, const char *fn, int type, const fmi3ValueReference vr[], size_t n,
                           size_t nValues, const void *values, double (*load)(const void *, size_t)) {
    size_t i;
    LIVE();
    if (nValues != n) return (fmi3Status)cs_refuse(M, fn, "arrays are not supported (nValues != nValueReferences)");
    if (cs_check_arrays(M, fn, vr, n, values) != NH_OK) return fmi3Error;
    for (i = 0; i < n; i++) {
        double d = load(values, i);
        Status st = cs_set(M, fn, type, &vr[i], 1, &d);
        if (st != NH_OK) return (fmi3Status)st;
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Int32 values[], size_t nValues) {
    return get_each(instance, "fmi3GetInt32", T_INTEGER, valueReferences, nValueReferences, nValues, values, store_int32);
}
fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Int32 values[], size_t nValues) {
    return set_each(instance, "fmi3SetInt32", T_INTEGER, valueReferences, nValueReferences, nValues, values, load_int32);
}

fmi3Status fmi3GetUInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3UInt32 values[], size_t nValues) {
    (void)valueReferences;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3GetUInt32", valueReferences, nValueReferences, values);
}
fmi3Status fmi3SetUInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3UInt32 values[], size_t nValues) {
    (void)valueReferences;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3SetUInt32", valueReferences, nValueReferences, values);
}

fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Int64 values[], size_t nValues) {
    (void)valueReferences;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3GetInt64", valueReferences, nValueReferences, values);
}
fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Int64 values[], size_t nValues) {
    (void)valueReferences;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3SetInt64", valueReferences, nValueReferences, values);
}

fmi3Status fmi3GetUInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3UInt64 values[], size_t nValues) {
    (void)valueReferences;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3GetUInt64", valueReferences, nValueReferences, values);
}
fmi3Status fmi3SetUInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3UInt64 values[], size_t nValues) {
    (void)valueReferences;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3SetUInt64", valueReferences, nValueReferences, values);
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Boolean values[], size_t nValues) {
    return get_each(instance, "fmi3GetBoolean", T_BOOLEAN, valueReferences, nValueReferences, nValues, values, store_boolean);
}
fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Boolean values[], size_t nValues) {
    return set_each(instance, "fmi3SetBoolean", T_BOOLEAN, valueReferences, nValueReferences, nValues, values, load_boolean);
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3String values[], size_t nValues) {
    (void)valueReferences;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3GetString", valueReferences, nValueReferences, values);
}
fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3String values[], size_t nValues) {
    (void)valueReferences;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3SetString", valueReferences, nValueReferences, values);
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3GetBinary", valueReferences, nValueReferences, values);
}
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)valueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return wrong_type(instance, "fmi3SetBinary", valueReferences, nValueReferences, values);
}
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
    (void)valueReferences;
    (void)values;
    return wrong_type(instance, "fmi3GetClock", valueReferences, nValueReferences, values);
}
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    (void)valueReferences;
    (void)values;
    return wrong_type(instance, "fmi3SetClock", valueReferences, nValueReferences, values);
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference;
    (void)nDependencies;
    UNSUPPORTED(fmi3GetNumberOfVariableDependencies);
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies) {
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    UNSUPPORTED(fmi3GetVariableDependencies);
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    LIVE();
    return (fmi3Status)cs_get_state(M, (void **)FMUState);
}
fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    LIVE();
    return (fmi3Status)cs_set_state(M, FMUState);
}
fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    LIVE();
    if (FMUState != NULL) {
        cs_free_state(*FMUState);
        *FMUState = NULL;
    }
    return fmi3OK;
}
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    (void)FMUState;
    LIVE();
    NEED(size, "the size pointer");
    *size = cs_state_size();
    return fmi3OK;
}
fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    LIVE();
    return (fmi3Status)cs_serialize(M, FMUState, (unsigned char *)serializedState, size);
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    LIVE();
    return (fmi3Status)cs_deserialize(M, (const unsigned char *)serializedState, size, (void **)FMUState);
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed, fmi3Float64 sensitivity[],
                                        size_t nSensitivity) {
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    UNSUPPORTED(fmi3GetDirectionalDerivative);
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    UNSUPPORTED(fmi3GetAdjointDerivative);
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) { UNSUPPORTED(fmi3EnterConfigurationMode); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) { UNSUPPORTED(fmi3ExitConfigurationMode); }

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    (void)qualifiers;
    UNSUPPORTED(fmi3GetIntervalDecimal);
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    UNSUPPORTED(fmi3GetIntervalFraction);
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    UNSUPPORTED(fmi3GetShiftDecimal);
}
fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    UNSUPPORTED(fmi3GetShiftFraction);
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    UNSUPPORTED(fmi3SetIntervalDecimal);
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    UNSUPPORTED(fmi3SetIntervalFraction);
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    UNSUPPORTED(fmi3SetShiftDecimal);
}
fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    UNSUPPORTED(fmi3SetShiftFraction);
}
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) { UNSUPPORTED(fmi3EvaluateDiscreteStates); }
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate;
    (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined;
    (void)nextEventTime;
    UNSUPPORTED(fmi3UpdateDiscreteStates);
}

/* Model Exchange: not provided */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) { UNSUPPORTED(fmi3EnterContinuousTimeMode); }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    (void)enterEventMode;
    (void)terminateSimulation;
    UNSUPPORTED(fmi3CompletedIntegratorStep);
}
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    UNSUPPORTED(fmi3SetTime);
}
fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates;
    (void)nContinuousStates;
    UNSUPPORTED(fmi3SetContinuousStates);
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    (void)derivatives;
    (void)nContinuousStates;
    UNSUPPORTED(fmi3GetContinuousStateDerivatives);
}
fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    (void)eventIndicators;
    (void)nEventIndicators;
    UNSUPPORTED(fmi3GetEventIndicators);
}
fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates;
    (void)nContinuousStates;
    UNSUPPORTED(fmi3GetContinuousStates);
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    (void)nominals;
    (void)nContinuousStates;
    UNSUPPORTED(fmi3GetNominalsOfContinuousStates);
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    LIVE();
    NEED(nEventIndicators, "nEventIndicators");
    *nEventIndicators = 0;
    return fmi3OK;
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    LIVE();
    NEED(nContinuousStates, "nContinuousStates");
    *nContinuousStates = 0;
    return fmi3OK;
}

/* Co-Simulation */
fmi3Status fmi3EnterStepMode(fmi3Instance instance) { UNSUPPORTED(fmi3EnterStepMode); }
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)valueReferences;
    (void)nValueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    UNSUPPORTED(fmi3GetOutputDerivatives);
}
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    Status s;
    (void)noSetFMUStatePriorToCurrentPoint;
    LIVE();
    s = cs_do_step(M, currentCommunicationPoint, communicationStepSize);
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = cs_time(M);
    return (fmi3Status)s;
}
fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference;
    (void)activationTime;
    UNSUPPORTED(fmi3ActivateModelPartition);
}
