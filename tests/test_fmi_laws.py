"""Law FMUs (FMI 2.0 and 3.0, gcc-compiled, loaded by fmpy) against the Python laws."""

import numpy as np
import pytest
from fmi_support import CART_LAWS, EXPORTS, VERSIONS, cart_states

from nonholo_ctrl.fmi import _spec
from nonholo_ctrl.fmi.host import FmuInstance


def _python_law(name):
    kw = {k: v for k, v in EXPORTS[name].items() if k != "dt"}
    return _spec.LAWS[name].build(**kw)


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", CART_LAWS)
def test_cart_law_outputs_equal_python(fmus, name, version):
    """10^4 states (x_e = 0, alpha = -pi, the goal, 1e-15 from it): |FMU - Python| <= 1e-12 at t = 0."""
    law = _python_law(name)
    goal = getattr(law, "goal", np.zeros(3))
    q = cart_states(goal)
    inst = FmuInstance(fmus[name, version])
    out = np.empty((len(q), 2))
    for i, qi in enumerate(q):
        inst.set_many(("x", "y", "theta"), qi)
        out[i] = inst.get("v", "omega")
    ref = law.output(0.0, law.initial_state(q), q)
    assert np.max(np.abs(out - ref)) <= 1e-12
    assert np.all(out[1000:1100, 0] == ref[1000:1100, 0])  # at and 1e-15 from the goal: identical v
    inst.free()


@pytest.mark.parametrize("version", VERSIONS)
def test_time_varying_law_follows_counted_time(fmus, version):
    """Pomet's law depends on t: after 123 steps the FMU evaluates it at t = 123 dt (counted, not summed)."""
    law = _python_law("pomet")
    inst = FmuInstance(fmus["pomet", version])
    q = np.array([0.4, -0.3, 0.2])
    inst.set_many(("x", "y", "theta"), q)
    for _ in range(123):
        inst.step()
    t = 123 * EXPORTS["pomet"]["dt"]
    assert inst.get("time")[0] == t
    np.testing.assert_allclose(inst.get("v", "omega"), law.output(t, law.initial_state(q), q), rtol=0, atol=1e-12)
    inst.free()
