"""Names and units of the signals that laws and plants exchange, written once for every adapter.

Frames: x east, y north (metres), theta counter-clockwise from the x-axis (radians), as in (3.1).
"""

from __future__ import annotations

from nonholo_ctrl.description import Signal

#: The cart's configuration q = (x, y, theta) of (3.1): measured by cart laws, output of cart plants.
CART_STATE = (
    Signal("x", "m", "position along the x-axis (east)"),
    Signal("y", "m", "position along the y-axis (north)"),
    Signal("theta", "rad", "heading, counter-clockwise from the x-axis"),
)
#: The cart's input u = (v, omega) of (3.1).
CART_COMMAND = (
    Signal("v", "m/s", "tangential (forward) velocity"),
    Signal("omega", "rad/s", "angular velocity, counter-clockwise"),
)
#: The actual velocities (v_r, omega_r) of the torque-input cart, states of its velocity loop (3.46)-(3.47).
CART_VELOCITIES = (
    Signal("v_r", "m/s", "the cart's actual speed (3.46)"),
    Signal("omega_r", "rad/s", "the cart's actual turning rate (3.47)"),
)
#: The input (v_0, omega) of the car with trailers (5.1).
TRAILER_COMMAND = (
    Signal("v0", "m/s", "the car's tangential velocity"),
    Signal("omega", "rad/s", "the car's angular velocity"),
)
#: The input (u_1, u_2) of the chained system (6.10).
CHAINED_COMMAND = (
    Signal("u1", "", "chained input u_1 (drives x_1)"),
    Signal("u2", "", "chained input u_2 (drives x_2)"),
)


def chained_state(n: int) -> tuple[Signal, ...]:
    """The state signals x_1..x_n of the chained system (6.10).

    Parameters
    ----------
    n : int
        The chained dimension.

    Returns
    -------
    tuple of Signal
        ``x1`` .. ``x<n>`` (no unit).
    """
    return tuple(Signal(f"x{j}", "", f"chained coordinate x_{j}") for j in range(1, n + 1))


def trailer_state(n_trailers: int) -> tuple[Signal, ...]:
    """The state signals (x, y, theta_0..theta_n) of the car with trailers (5.1): the rear trailer's axle centre and
    every unit's heading.

    Parameters
    ----------
    n_trailers : int
        The number of trailers n.

    Returns
    -------
    tuple of Signal
        ``x``, ``y`` (m), ``theta0`` .. ``theta<n>`` (rad).
    """
    return (
        Signal("x", "m", "rear trailer's axle centre, x"),
        Signal("y", "m", "rear trailer's axle centre, y"),
        *[Signal(f"theta{i}", "rad", "the car's heading" if i == 0 else f"trailer {i}'s heading")
          for i in range(n_trailers + 1)],
    )
