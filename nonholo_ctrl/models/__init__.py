"""Plant models: the cart and its torque extension (chapter 3), the car with trailers (5.1), chained systems (6.10)."""

from nonholo_ctrl.models.car_trailers import CarTrailers
from nonholo_ctrl.models.chained import ChainedSystem
from nonholo_ctrl.models.unicycle import DynamicUnicycle, Unicycle

__all__ = ["CarTrailers", "ChainedSystem", "DynamicUnicycle", "Unicycle"]
