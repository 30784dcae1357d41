"""The BSP tree lives in glpipe/bsp.py: both backends draw in its order."""
from ..bsp import Node, Polygon, back_to_front, build, count, split  # noqa: F401
