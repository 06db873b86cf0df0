"""Array layout shared by the controller kernels.

Controller parameters are a float64 array ``cp`` of shape (2, NP): row 0 is the elevation axis (psi),
row 1 the azimuth axis (phi). Controller state is a float64 array ``cs`` of shape (2, NS). Diagnostics
written by every step are a float64 array ``diag`` of shape (2, ND). Column indices are named here.
The reference ``r`` handed to ``step`` has shape (3, 3): rows psi, phi (q, dq, ddq in rad, rad/s,
rad/s^2, Table I angles) and the ballast command (r[2, 0] in MU).
"""

# --- parameter columns -------------------------------------------------------------------
TS = 0  # sample time [s]
A_N = 1  # nominal inertia a_n [kg*m^2]
LAM = 2  # surface gain Lambda [1/s]
ETA1 = 3  # RIC gain eta1 = a_n*lambda1 [N*m*s/rad]
ETA2 = 4  # switching gain eta2 = a_n*lambda2 [N*m*s/rad * rad/s = N*m]
KK = 5  # k of (27), in [0, 1)
PHI_BL = 6  # boundary layer width of sat(sigma/Phi) [rad/s]; 0 = sgn
WF = 7  # velocity filter natural frequency [rad/s]
ZF = 8  # velocity filter damping [-]
PA = 9  # nominal propeller quadratic coefficient [N*m/MU^2]
PB = 10  # nominal propeller linear coefficient [N*m/MU]
SIGNED = 11  # 1: signed propeller (tail), 0: one-directional (main)
U_MIN = 12  # input limit [MU]
U_MAX = 13  # input limit [MU]
N_LEAD = 14  # number of inverse-motor lead stages (0, 1, 2)
T_M = 15  # nominal motor time constant compensated by the lead [s]
T_C = 16  # lead realisation time constant [s]
AW = 17  # 1: conditional-integration anti-windup
WQ = 18  # DOB Q-filter bandwidth [rad/s] (DOB-SMC only)
NP = 19

# --- state columns -----------------------------------------------------------------------
VF1 = 0  # velocity filter: filtered angle [rad]
VF2 = 1  # velocity filter: estimated rate [rad/s]
IE = 2  # integral of the tracking error [rad*s]
LD1 = 3  # lead stage 1 state [MU]
LD2 = 4  # lead stage 2 state [MU]
SAT = 5  # last saturation side: -1 low, 0 none, +1 high
F1 = 6  # DOB: G(s) q [rad]
F2 = 7  # DOB: s G(s) q [rad/s]
G1 = 8  # DOB: G(s) tau [N*m]
G2 = 9  # DOB: s G(s) tau [N*m/s]
TAU_APPLIED = 10  # torque the last saturated command delivers at steady state [N*m]
NS = 11

# --- diagnostics columns -----------------------------------------------------------------
D_SIGMA = 0  # sliding variable [rad/s]
D_DHAT = 1  # disturbance estimate tau_dis_hat [N*m]
D_TAU = 2  # commanded torque [N*m]
ND = 3
