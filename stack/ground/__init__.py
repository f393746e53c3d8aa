"""Ground segmentation: the cloth simulation filter (Zhang et al. 2016) in the authors' particle order."""

from __future__ import annotations

from stack.ground.cloth import ClothGrid
from stack.ground.config import CSFConfig
from stack.ground.csf import CSFResult, cloth_simulation_filter

__all__ = ["CSFConfig", "CSFResult", "ClothGrid", "cloth_simulation_filter"]
