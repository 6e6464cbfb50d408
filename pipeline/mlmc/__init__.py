"""Multilevel Monte Carlo over grids: the estimators (`estimators`) and the runs on the solver (`runs`)."""
