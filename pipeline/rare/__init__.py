"""Subset simulation: the algorithm (`subset`) and its study on the solver (`study`)."""
