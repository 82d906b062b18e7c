"""Column layout of the plant's state array (n, NS) and feature array (n, NF): the state first,
then the nonlinear terms the right-hand side is linear in (:mod:`sim.vehicle`)."""

# --- state (columns of the state array, shape (n, NS)) --------------------------------------------
VX, VY, R, PHI, PHID, S, AXF, AYF = range(8)
OMEGA = slice(8, 12)       # wheel speeds, rad/s
KAPPA = slice(12, 16)
ALPHA = slice(16, 20)      # relaxed tan(alpha)
SLIP = slice(12, 20)
TM = slice(20, 24)         # actual motor torque, N m
P = slice(24, 28)          # caliper pressure, Pa
Z = slice(28, 32)          # brake stiction deflection, rad
NS = 32

# --- extra features after the state (columns NS.. of the feature array) ---------------------------
SFX, SFY, MZ, DRAG, RVX, RVY, SINROLL, SINGRADE, GLAT = range(NS, NS + 9)
TCMD = slice(41, 45)
PCMD = slice(45, 49)
F8 = slice(49, 57)         # tire forces [F_x (4), F_y (4)] in the wheel frames
FXW = slice(49, 53)
TB = slice(57, 61)         # brake friction torque, positive opposing forward rotation
RR = slice(61, 65)         # rolling-resistance moment
CSLIP = slice(65, 73)      # |u| / sigma * slip, the decay term of the slip relaxation
NF = 73
