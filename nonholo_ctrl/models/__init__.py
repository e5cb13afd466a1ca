"""Plant models: the cart and its torque extension (chapter 3)."""

from nonholo_ctrl.models.unicycle import DynamicUnicycle, Unicycle

__all__ = ["DynamicUnicycle", "Unicycle"]
