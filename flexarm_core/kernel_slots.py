"""Named slots of the compiled loop's flat arrays (one source for the kernel and its callers).

The kernel works on plain float arrays so that numba compiles one loop for every scenario; each
array's layout is fixed here, by name:

- ``P_*``: the parameter vector of one run (`N_PARAMS` floats; codes and flags as floats);
- ``D_*``: the controller design vector (gains, discrete coefficients, feedforward constants),
  computed inside the kernel from the P slots (and recomputable there: a redesign);
- ``X_*``: the controller's memory (filter states, the delayed voltage);
- ``S_*``: rows of the signal array, in `SIGNALS` order;
- ``M_*``: the result vector: the metrics in `METRICS` order, then run status;
- ``W_*``: the work counters (`W_*` kinds name why a run was aborted);
- ``T_*``: the cancel token's cells (an int64 array the caller owns).
"""

from __future__ import annotations

# --- parameters of one run (P) ---------------------------------------------------------------
N_PARAMS = 30
(
    P_J,              # motor inertia [kg m^2]
    P_NU,             # viscous friction [N m s]
    P_KMOT,           # motor constant [N m / V]
    P_N,              # gear ratio [-]
    P_L,              # beam length [m]
    P_C,              # beam stiffness [N m]
    P_M,              # true tip mass [kg]
    P_GC,             # Coulomb friction on the motor shaft [N m]
    P_UMAX,           # voltage limit [V]
    P_TS,             # sample time [s]
    P_ENC_RES,        # encoder resolution [rad] (0: perfect)
    P_NOISE_STD,      # gauge noise std [N m] (0: none)
    P_SEED,           # noise seed (an integer < 2^32, exact in a float)
    P_OUTER_POLE,     # a [rad/s]
    P_INNER_POLE,     # p [rad/s]
    P_DESIGN_M,       # tip mass the design assumes [kg]
    P_METHOD,         # discretisation code (discretize.METHOD_CODES)
    P_ANTI_WINDUP,    # 1: condition the inner controller on the clipped voltage
    P_DELAY,          # computation delay [samples]: 0 or 1
    P_OPEN_LOOP,      # 1: apply u_open instead of the controller's output
    P_WORK_BASE,      # work budget: allowance at the start [work units]
    P_WORK_PER_SAMPLE,  # work budget: allowance added per sample [work units]
    P_CANCEL_EVERY,   # samples between two looks at the cancel flag
    P_ADAPT_ENABLED,  # adaptive GPI (SPEC 9, kernel_adaptive): 1 on
    P_ADAPT_THRESHOLD,  # |d| / its scale needed to declare [-]
    P_ADAPT_MIN_WINDOW,  # [s] shortest window
    P_ADAPT_MAX_WINDOW,  # [s] give up after
    P_ADAPT_BLEND,    # [s] hub reference / feedforward blend after the switch
    P_ADAPT_M_MIN,    # [kg] lightest tip mass an estimate may mean
    P_ADAPT_M_MAX,    # [kg] heaviest
) = range(N_PARAMS)

# --- controller design (D) -------------------------------------------------------------------
N_DESIGN = 18
(
    D_W2, D_A, D_B,                              # design omega_0^2, motor gain, motor pole
    D_GAMMA2, D_GAMMA1, D_GAMMA0,                # outer gains (paper 22)
    D_ALPHA3, D_ALPHA2, D_ALPHA1, D_ALPHA0,      # inner gains (paper 28)
    D_BO0, D_BO1, D_AO1,                         # outer: (bo0 z + bo1) / (z + ao1)
    D_BI0, D_BI1, D_BI2, D_AI1, D_AI2,           # inner: (bi0 z^2 + bi1 z + bi2) / (z^2 + ai1 z + ai2)
) = range(N_DESIGN)

# --- controller memory (X) -------------------------------------------------------------------
N_CTRL = 4
X_ZO, X_Z1, X_Z2, X_U_DELAYED = range(N_CTRL)  # transposed direct form II states; u_{k-1}

# --- signals (S), in SIGNALS order -----------------------------------------------------------
N_SIGNALS = 12
(S_T, S_THETA_T_REF, S_THETA_T, S_THETA_M_REF, S_THETA_MR, S_THETA_M, S_ERROR, S_U,
 S_GAMMA, S_THETA_M_MEAS, S_GAMMA_MEAS, S_OMEGA0_HAT) = range(N_SIGNALS)

# --- results (M): metrics in METRICS order, then status --------------------------------------
N_METRICS = 16
(M_MAX_ABS_ERROR, M_RMS_ERROR, M_FINAL_ERROR, M_OVERSHOOT, M_SETTLING, M_PEAK_VOLTAGE,
 M_SATURATED, M_PEAK_TORQUE, M_MAX_DEFLECTION, M_MODEL_VALID, M_SETTLE_AFTER_MOVE,
 M_RESIDUAL_VIBRATION, M_OMEGA0_ESTIMATE, M_TIP_MASS_ESTIMATE, M_IDENTIFIED_AT,
 M_RMS_VOLTAGE_AFTER_MOVE) = range(N_METRICS)
N_RESULTS = N_METRICS + 6
M_DIVERGED = N_METRICS      # 1.0 when a state left DIVERGED_LIMIT or u became non-finite
M_ABORT = N_METRICS + 1     # ABORT_* code
M_ABORT_T = N_METRICS + 2   # [s] time of the abort (NaN if none)
M_WORK = N_METRICS + 3      # work units spent (sum of the W_* counters)
M_N_OK = N_METRICS + 4      # samples simulated before a stop
M_LOOP_N = N_METRICS + 5    # size of the closed-loop matrix in F (the rest is zero padding)

# --- work counters (W) and abort reasons -----------------------------------------------------
N_WORK = 3
W_EVENTS, W_NEWTON, W_PROPAGATIONS = range(N_WORK)
WORK_KINDS = ("friction events", "Newton iterations", "partial-step propagations")
ABORT_NONE, ABORT_BUDGET_EVENTS, ABORT_BUDGET_NEWTON, ABORT_BUDGET_PROPAGATIONS, \
    ABORT_CANCELLED = range(5)  # ABORT_BUDGET_<kind> = 1 + W_<kind>

# --- cancel token (T) ------------------------------------------------------------------------
N_TOKEN = 2
T_CANCEL, T_STARTED = range(N_TOKEN)  # flag set by the caller; runs started (approximate)

# --- closed loop -----------------------------------------------------------------------------
N_LOOP = 7       # [x (4), outer filter state, inner filter states (2)]
N_LOOP_MAX = 14  # + the delayed voltage with a one-sample computation delay; the modal plant
#                  of SPEC 8 has 2 (N + 1) <= 10 plant states instead of 4

MAX_EVENTS_PER_SAMPLE = 16  # friction events handled in one sample; bounds the work per step
DIVERGED_LIMIT = 1e6  # [rad] a state past this is a diverged run: stop and say so
MODEL_DEFLECTION_LIMIT = 0.1  # [rad] |theta_m - theta_t|: tip deflection within 10 % of L
