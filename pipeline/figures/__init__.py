"""Figures of the products, as PNG files (matplotlib is imported here and nowhere else)."""
