"""The corridor of section 4.3 (Figures 4.4-4.6): follow six configurations with the PathFollower."""

import numpy as np

from nonholo_ctrl.experiments.chapter4 import CORRIDOR, CORRIDOR_Q0, config_error, corridor_follower
from nonholo_ctrl.models.unicycle import Unicycle
from nonholo_ctrl.simulate import simulate

follower = corridor_follower(gamma=2.0, k=2.0)
result = simulate(Unicycle(), follower, CORRIDOR_Q0, 40.0, 0.005, method="euler")
print("arc lengths d_i (4.7):", np.round(follower.arc_lengths, 6))
print("final configuration error to p6:", config_error(result.states[-1], CORRIDOR[-1]))
