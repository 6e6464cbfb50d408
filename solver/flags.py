"""Numba compilation flags shared by every kernel.

Full ``fastmath`` would assume no NaNs and break the admissibility guards; only contraction (FMA),
reciprocal approximation of divisions and reassociation are allowed (design.md 7).
"""
FASTMATH = {"contract", "arcp"}
