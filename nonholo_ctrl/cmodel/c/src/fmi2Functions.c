/* FMI 2.0 Co-Simulation: a thin adapter from the fmi2 API onto the shared layer (cosim.c). Every function that
 * takes an instance returns fmi2Error for one that is NULL or not live (cs_alive) and checks its pointers. */
#include <stdarg.h>
#include <string.h>

#include "cosim.h"
#include "fmi2Functions.h"

#define M ((Instance *)c)
#define LIVE() NH_REQUIRE_LIVE(M, fmi2Error)
#define NEED(ptr, what) NH_REQUIRE_POINTER(M, ptr, what, fmi2Error)
#define UNSUPPORTED(fn) NH_UNSUPPORTED(M, #fn, fmi2Status, fmi2Error)

static void emit2(const Instance *m, Status status, const char *category, const char *message) {
    ((fmi2CallbackLogger)m->callback)(m->env, m->name, (fmi2Status)status, category, message);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    LIVE();
    if (nCategories > 0 && categories == NULL) NEED(categories, "the category array");
    M->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    const fmi2CallbackFunctions *cb = functions;
    Instance tmp = {0};
    (void)fmuResourceLocation;
    (void)visible;
    if (fmuType != fmi2CoSimulation) {
        if (cb != NULL && cb->logger != NULL) {
            tmp.name = (char *)(instanceName ? instanceName : "?");
            tmp.emit = emit2;
            tmp.callback = (void (*)(void))cb->logger;
            tmp.env = cb->componentEnvironment;
            tmp.logging_on = 1;
            cs_log(&tmp, NH_ERROR, "logStatusError", "this FMU supports Co-Simulation only");
        }
        return NULL;
    }
    return cs_instantiate(instanceName, fmuGUID, loggingOn, emit2,
                          (cb != NULL && cb->logger != NULL) ? (void (*)(void))cb->logger : NULL,
                          cb != NULL ? cb->componentEnvironment : NULL);
}

void fmi2FreeInstance(fmi2Component c) { cs_free(M); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    LIVE();
    if (M->state != ST_INSTANTIATED) return (fmi2Status)cs_fail(M, "fmi2SetupExperiment after initialization");
    M->t_base = startTime;
    M->v[0] = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    LIVE();
    return (fmi2Status)cs_enter_initialization(M, M->t_base);
}
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { LIVE(); return (fmi2Status)cs_exit_initialization(M); }
fmi2Status fmi2Terminate(fmi2Component c) { LIVE(); return (fmi2Status)cs_terminate(M); }
fmi2Status fmi2Reset(fmi2Component c) { LIVE(); return (fmi2Status)cs_reset(M); }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    LIVE();
    return (fmi2Status)cs_get(M, "fmi2GetReal", T_REAL, vr, nvr, value);
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    LIVE();
    return (fmi2Status)cs_set(M, "fmi2SetReal", T_REAL, vr, nvr, value);
}

/* Integer and Boolean variables are stored as doubles: one value at a time through cs_get / cs_set. */
static fmi2Status get_int(fmi2Component c, const char *fn, int type, const fmi2ValueReference vr[], size_t nvr,
                          int value[]) {
    size_t i;
    double d;
    LIVE();
    if (cs_check_arrays(M, fn, vr, nvr, value) != NH_OK) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        Status s = cs_get(M, fn, type, &vr[i], 1, &d);
        if (s != NH_OK) return (fmi2Status)s;
        value[i] = (int)d;
    }
    return fmi2OK;
}
static fmi2Status set_int(fmi2Component c, const char *fn, int type, const fmi2ValueReference vr[], size_t nvr,
                          const int value[]) {
    size_t i;
    LIVE();
    if (cs_check_arrays(M, fn, vr, nvr, value) != NH_OK) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        double d = type == T_BOOLEAN ? (value[i] != 0) : (double)value[i];
        Status s = cs_set(M, fn, type, &vr[i], 1, &d);
        if (s != NH_OK) return (fmi2Status)s;
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    return get_int(c, "fmi2GetInteger", T_INTEGER, vr, nvr, value);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    return get_int(c, "fmi2GetBoolean", T_BOOLEAN, vr, nvr, value);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    return set_int(c, "fmi2SetInteger", T_INTEGER, vr, nvr, value);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    return set_int(c, "fmi2SetBoolean", T_BOOLEAN, vr, nvr, value);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr;
    (void)value;
    LIVE();
    if (nvr == 0) return fmi2OK;
    UNSUPPORTED(fmi2GetString);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)vr;
    (void)value;
    LIVE();
    if (nvr == 0) return fmi2OK;
    UNSUPPORTED(fmi2SetString);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    LIVE();
    return (fmi2Status)cs_get_state(M, (void **)FMUstate);
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    LIVE();
    return (fmi2Status)cs_set_state(M, FMUstate);
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    LIVE();
    if (FMUstate != NULL) {
        cs_free_state(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    LIVE();
    NEED(size, "the size pointer");
    *size = cs_state_size();
    return fmi2OK;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    LIVE();
    return (fmi2Status)cs_serialize(M, FMUstate, (unsigned char *)serializedState, size);
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    LIVE();
    return (fmi2Status)cs_deserialize(M, (const unsigned char *)serializedState, size, (void **)FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    UNSUPPORTED(fmi2GetDirectionalDerivative);
}

/* Co-Simulation */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    UNSUPPORTED(fmi2SetRealInputDerivatives);
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    UNSUPPORTED(fmi2GetRealOutputDerivatives);
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    LIVE();
    return (fmi2Status)cs_do_step(M, currentCommunicationPoint, communicationStepSize);
}
fmi2Status fmi2CancelStep(fmi2Component c) { UNSUPPORTED(fmi2CancelStep); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    (void)value;
    UNSUPPORTED(fmi2GetStatus);
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    LIVE();
    if (s == fmi2LastSuccessfulTime) {
        NEED(value, "the value pointer");
        *value = cs_time(M);
        return fmi2OK;
    }
    UNSUPPORTED(fmi2GetRealStatus);
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s;
    (void)value;
    UNSUPPORTED(fmi2GetIntegerStatus);
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s;
    (void)value;
    UNSUPPORTED(fmi2GetBooleanStatus);
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s;
    (void)value;
    UNSUPPORTED(fmi2GetStringStatus);
}
