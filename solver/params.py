"""Solver parameters: one flat NamedTuple of floats and integer codes, passed to every kernel."""
from typing import NamedTuple


class Params(NamedTuple):
    """Numbers the kernels need; codes are those of ``state.py``.  SI units."""

    g1: float  # solid gamma
    pi1: float  # solid p_inf (Pa)
    cv1: float  # solid cv (J/kg/K)
    g2: float  # gas gamma
    pi2: float  # gas p_inf (Pa)
    cv2: float  # gas cv (J/kg/K)
    dx: float  # cell size (m)
    cfl: float
    order: int  # 1 or 2
    limiter: int  # 0 minmod, 1 van Leer
    star: int  # 0 isentrope, 1 Hugoniot star phase states
    bc_left: int
    v_left: float  # lab-frame velocity of the left boundary face (m/s), piston only
    bc_right: int
    v_right: float  # lab-frame velocity of the right boundary face (m/s), piston only
    hotspot: int  # 1 = evaluate the pore-surface model and its E_hs source
    A_B: float  # configuration energy amplitude A (J/kg)
    m_B: float
    n_B: float
    a0_B: float
    conductivity: float  # lambda_s (W/m/K)
    n_prof: float  # profile exponent n
    p_ref: float  # pre-shock pressure of the core Hugoniot (Pa)
    rho_s_ref: float  # pre-shock solid density of the core Hugoniot (kg/m3)
    Z: float  # Arrhenius prefactor (1/s)
    T_act: float  # activation temperature (K)
    prefactor: int  # 0 gas mass fraction, 1 solid mass fraction
    flow: int = 0  # state.FLOW_INSTANT (F0) or state.FLOW_FINITE_RATE (F2)
    mu_acc: float = 0.0  # F2: mu = mu_acc S_I/(Z_s + Z_g) (physics.md 1.3)
    inv_tau: float = 0.0  # F2: > 0 replaces the state-dependent rate by a fixed relaxation time 1/inv_tau
    source: int = 0  # state.SOURCE_CONFIGURATION (physics.md 5.5) or state.SOURCE_DISSIPATION (F2, docs/energy.md)
    f_diss: float = 1.0  # dissipation route: the fraction of the solid's relaxation dissipation the pore walls take
    shell: int = 0  # state.HOTSPOT_CLOSURE (physics.md 5.6) or state.HOTSPOT_SHELL (docs/hotspot_shell.md)
    shell_nodes: int = 16  # radial nodes of the shell grid (shell.shell_grid)
    shell_stretch: float = 6.0  # clustering of the shell's nodes at the pore surface (shell.shell_nodes)
    heat: float = 0.0  # heat of reaction Q released in the shell (J/kg)
    material: int = 0  # 1 = carry the material-frame accumulators with the solid (solver/material.py)
    rest_tol: float = 0.0  # |u| <= rest_tol |v_left| ahead of a piston's wave counts as rest (integrate.rest_front); 0: none
