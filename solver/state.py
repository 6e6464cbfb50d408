"""State layout and index constants.

Arrays are laid out ``(variable, x, realization)`` with the realization axis innermost and contiguous,
so that one pass over a face or a cell serves a whole batch of realizations (physics.md 4.1,
design.md 7).  The x axis carries ``NG`` ghost cells on each side.

Conserved state ``U`` (the six-equation relaxation system of physics.md 4.1 plus passive scalars):

========  =========================================================  =========
index     quantity                                                   units
========  =========================================================  =========
A_S       solid volume fraction alpha_s (non-conservative)           1
ARS       alpha_s rho_s, solid partial density                       kg m-3
ARG       alpha_g rho_g, gas partial density                         kg m-3
MOM       rho u, mixture momentum                                    kg m-2 s-1
ENE       rho E, mixture total energy                                J m-3
ARES      alpha_s rho_s e_s, solid internal energy (non-conservative) J m-3
AREG      alpha_g rho_g e_g, gas internal energy (non-conservative)   J m-3
NGP       N_g, pores per unit volume (conserved density)             m-3
EHS       alpha_s rho_s E_hs, hot-spot heat (solid-mass weighted)    J m-3
INF       rho f, f = inflow_fraction (mixture-mass weighted tracer)   kg m-3
========  =========================================================  =========

``inflow_fraction`` f is a passive tracer of the material that entered through the piston face x = 0
(physics.md 4.5: the piston is an inflow through a fixed face): f = 1 in the piston's ghost cells, f = 0
in the initial bed, advected with the mixture mass like n_g.  A cell holds bed material where
f < BED_FRACTION (the rule every statistic uses, physics.md 6.4).

Primitive state ``W`` (what MUSCL reconstructs, physics.md 4.4): alpha_s, rho_s, rho_g, u, p and the
specific scalars n_g = N_g/rho (pores per kg), E_hs (J per kg of solid) and the inflow fraction f, then the
pressure disequilibrium dp = p_s - p_g.  ``p`` is the mixture stress P = alpha_s p_s + alpha_g p_g, so the
phase pressures are p_s = P + alpha_g dp and p_g = P - alpha_s dp; under instantaneous relaxation (F0)
dp = 0 and p_s = p_g = P exactly (docs/finite_rate.md).
"""

NG = 2  # ghost cells per side (MUSCL needs two)

# Realizations advanced together in one block of SIMD lanes (solver/scheme.py): a batch is cut into blocks
# of LANES realizations, the last block takes what is left.  Every lane executes the same IEEE operations
# whether LLVM runs it in a vector or in the scalar remainder of a loop (no fast-math, solver/flags.py),
# so neither the block width nor the lane position changes a realization's bits (tests/test_bench.py).
LANES = 32
# doubles per SIMD vector (8 with AVX-512, 4 with AVX2): integrate.integrate pads a batch to a multiple of
# this, so every lane of every block runs in the vector body of the lane loops
VECTOR_LANES = 8

# conserved variables
A_S = 0
ARS = 1
ARG = 2
MOM = 3
ENE = 4
ARES = 5
AREG = 6
NGP = 7
EHS = 8
INF = 9
NVAR = 10

# conservative components whose totals and boundary fluxes are tracked (physics.md 9.8; the hot-spot
# reservoir for the energy audit of docs/energy.md)
TRACKED = (ARS, ARG, MOM, ENE, EHS)

# primitive variables
W_A = 0
W_RS = 1
W_RG = 2
W_U = 3
W_P = 4
W_NG = 5
W_EHS = 6
W_INF = 7
W_DP = 8  # p_s - p_g: 0 under instantaneous relaxation (F0), finite under F2 (physics.md 1.3)
NPRIM = 9

# a cell holds bed material (not material injected through the piston face) where inflow_fraction < this
BED_FRACTION = 0.5

# realization status codes (0 = ok); the reason strings are in STATUS_REASONS
OK = 0
FAIL_ALPHA = 1  # alpha_s left (0, 1)
FAIL_PRESSURE = 2  # p + p_inf <= 0 after relaxation
FAIL_NAN = 3  # non-finite value
FAIL_DT = 4  # time step collapsed (dt < 1e-12 of the CFL estimate or max steps)

STATUS_REASONS = (
    "ok",
    "alpha_s left the open interval (0, 1)",
    "inadmissible relaxed pressure (p + p_inf <= 0)",
    "non-finite value (NaN or inf) in the state",
    "time step collapsed or step limit reached",
)

# output field codes (order of the solver's frame array)
F_ALPHA_S = 0
F_RHO = 1
F_U = 2
F_P = 3
F_T_S = 4
F_T_PS = 5
F_RATE = 6
F_E_HS = 7
F_INFLOW = 8
F_T_C = 9  # core temperature on the solid Hugoniot at p_s (physics.md 5.3): T_ps - T_c is the excess
# the phase states and the energy densities of the energy audit (docs/energy.md)
F_P_S = 10  # solid pressure p_s = P + alpha_g dp
F_P_G = 11  # gas pressure p_g = P - alpha_s dp
F_RHO_S = 12
F_RHO_G = 13
F_TOTAL_ENERGY = 14  # rho E of the conserved state (J m-3)
F_SOLID_ENERGY = 15  # alpha_s rho_s e_s (J m-3)
F_GAS_ENERGY = 16  # alpha_g rho_g e_g (J m-3)
F_HOTSPOT_ENERGY = 17  # alpha_s rho_s E_hs, the hot-spot reservoir (J m-3)
FIELD_NAMES = ("alpha_s", "rho", "u", "p", "T_s", "T_ps", "rate", "E_hs", "inflow_fraction", "T_c", "p_s", "p_g",
               "rho_s", "rho_g", "total_energy", "solid_internal_energy", "gas_internal_energy", "hotspot_energy")

# boundary codes
BC_PISTON = 0
BC_WALL = 1
BC_TRANSMISSIVE = 2
BOUNDARY_CODES = {"piston": BC_PISTON, "wall": BC_WALL, "transmissive": BC_TRANSMISSIVE}

LIMITER_CODES = {"minmod": 0, "vanleer": 1}
STAR_CODES = {"isentrope": 0, "hugoniot": 1}
PREFACTOR_CODES = {"gas_mass_fraction": 0, "solid_mass_fraction": 1}

# flow models (params.Params.flow): instantaneous pressure relaxation (F0, physics.md 4.3) or the
# finite-rate compaction law of F2 (physics.md 1.3, docs/finite_rate.md)
FLOW_INSTANT = 0
FLOW_FINITE_RATE = 2
FLOW_CODES = {"kapila": FLOW_INSTANT, "finite_rate": FLOW_FINITE_RATE}

# hot-spot heat sources (params.Params.source): the configuration-energy release beta_s Rdot of the paper
# (physics.md 5.5; not paid for by the flow) or the solid's dissipation in the finite-rate relaxation, taken
# out of the flow's energy (F2 only; docs/energy.md)
SOURCE_CONFIGURATION = 0
SOURCE_DISSIPATION = 1
SOURCE_CODES = {"configuration": SOURCE_CONFIGURATION, "dissipation": SOURCE_DISSIPATION}

# hot-spot models (params.Params.shell): the algebraic pore-surface closure of physics.md 5.6, or the heat
# equation in each pore's solid shell with thermal memory and the runaway criterion (docs/hotspot_shell.md)
HOTSPOT_CLOSURE = 0
HOTSPOT_SHELL = 1
HOTSPOT_MODELS = {"closure": HOTSPOT_CLOSURE, "shell": HOTSPOT_SHELL}

# rows of the per-realization shell record (integrate.integrate unpacks them into named outputs): the start time
# of the first step whose start state ran away (s, NaN: never), its cell and the first bed cell then (-1: never),
# and the shell audit in J m-2: hot-spot heat put into the shells, reaction heat released in them, their heat
# content at t_end, and the shell heat carried out through the boundary faces
(REC_RUNAWAY_TIME, REC_RUNAWAY_CELL, REC_BED_START, REC_HEAT_INPUT, REC_REACTION_HEAT, REC_HEAT_CONTENT,
 REC_HEAT_OUTFLOW) = range(7)
SHELL_RECORD_ROWS = 7
