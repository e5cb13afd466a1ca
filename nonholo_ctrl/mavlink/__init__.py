"""MAVLink: the simulated rover (SimRover), the frame conversion shared with the bridge, the CLI parts."""

from nonholo_ctrl.mavlink.sim_rover import SimRover

__all__ = ["SimRover"]
