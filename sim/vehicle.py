"""Batched 4WID vehicle dynamics: state layout, equations of motion and the derivative for RK4.

Model (all in the road plane, body axes x forward / y left / z up, ISO 8855; wheels 0 FL, 1 FR,
2 RL, 3 RR).  The reference point is the vehicle CoG with the body upright; the sprung mass rolls
about a roll axis h_roll below its CoG.

    m (dv_x/dt - r v_y) = sum F_xb - C_x v_x |v_x| - m g sin(theta_r)
    m (dv_y/dt + r v_x) - m_s h phi'' = sum F_yb - m g cos(theta_r) sin(phi_r)
    (J_x + m_s h^2) phi'' - m_s h (dv_y/dt + r v_x)
                          = -K_roll phi - C_roll phi' + m_s g h sin(phi + phi_r)
    J_z dr/dt = sum (x_i F_yb,i - y_i F_xb,i)
    J_w domega_i/dt = T_motor,i - T_brake,i - R F_x,i - f_r R F_z,i tanh(R omega_i / v_rr)

(the paper's eq. (1)-(3) as the truth model, with the roll-lateral coupling, the gravity moment
m_s g h sin(phi + phi_r) that eq. (1) omits, rolling resistance and gravity on grade and bank;
the two coupled lateral/roll equations are solved with cos(phi) = 1 in the coupling term, an
error below 0.4 % up to 5 deg of roll).  Tire slips relax to their kinematic values
(Pacejka 2006, eq. 7.9):

    sigma_k dkappa'/dt + |u| kappa' = R omega - u,    sigma_a dt'/dt + |u| t' = -v

with (u, v) the wheel-centre velocity in the wheel frame, so kappa' -> (R omega - u)/|u| and
t' -> -v/|u| = tan(alpha); at standstill they integrate slip velocity like a tire spring.  Below
``tire.low_speed`` contact damping is added.  F_z from static load, longitudinal transfer
(m h a_x / L), the roll moment K phi + C phi' (split front/rear) and the roll-centre and
unsprung parts of the lateral transfer, driven by the specific forces through a first-order
``suspension.load_lag``.  Quasi-static pitch theta_p = m_s h_p a_x / K_pitch (nose up positive,
like the grade).  Motors: first-order lag to the saturated command.  Brakes: first-order pressure
lag and an elasto-plastic (stick-slip) pad friction of capacity brake_gain * p.

Speed: the right-hand side is linear in a feature vector (the state plus a few nonlinear terms),
so one batched matmul with a constant matrix assembles it.  Quantities that move slowly within one
1 ms step are held over the four RK4 stages and refreshed by ``Plant.prepare``: the road
(grade, bank, mu at each wheel), the steering angles, the F_z-dependent tire coefficients (F_z
moves through the 20 ms load lag), the brake capacity, the wheel-centre speed |u| in the slip
relaxation, the rolling resistance and the motor torque/power limit.  Slower still, refreshed
once per 10 ms sensor sample: the gravity components of grade and bank (the car moves 0.3 m in
10 ms at 30 m/s), the drag C_x v_x |v_x| (changes < 0.1 % in 10 ms), the low-speed damping
fade and the slip-dependent relaxation lengths.
The mechanical states (velocities, roll, wheel speeds, slips, torques, brake stiction) are
otherwise integrated by plain RK4.
"""

from __future__ import annotations

import numpy as np

from estimator.conventions import G
from estimator.vehicle_config import VehicleParams
from sim.plant_params import PlantParams
from sim.tire import Coefficients, MagicFormula

# --- state layout (columns of the state array, shape (n, NS)) -------------------------------------
VX, VY, R, PHI, PHID, S, AXF, AYF = range(8)
OMEGA = slice(8, 12)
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

PER_VEHICLE = ("mass", "yaw_inertia", "roll_inertia", "roll_stiffness", "roll_damping",
               "drag_coefficient", "mu_scale")
"""Names of the vehicle quantities :class:`Plant` accepts as per-vehicle overrides (shape (n,))."""


def road_wheel_angles(swa: np.ndarray, vehicle: VehicleParams, ackermann: float) -> np.ndarray:
    """Road-wheel angles (..., 4) rad from the steering-wheel angle (...,) rad.

    Mean front angle swa / steering_ratio; the inner wheel turns more by ``ackermann`` times the
    full-Ackermann difference, tan(delta_in/out) = L tan(delta) / (L -/+ b/2 tan(delta)).
    """
    d = np.asarray(swa, dtype=float) / vehicle.steering_ratio
    L, hb = vehicle.wheelbase, vehicle.track_front / 2
    t = np.tan(d)
    left = np.arctan2(L * t, L - hb * t)
    right = np.arctan2(L * t, L + hb * t)
    out = np.zeros(d.shape + (4,))
    out[..., 0] = d + ackermann * (left - d)
    out[..., 1] = d + ackermann * (right - d)
    return out


def wheel_matrices(delta: np.ndarray, vehicle: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """Kinematic and force matrices for road-wheel angles ``delta`` (..., 4).

    Returns (kin (..., 3, 12), force (..., 8, 3)): [v_x, v_y, r] @ kin = [-u (4), -v (4), u (4)]
    (the omega part of the slip velocity R omega - u is added by the plant), and
    [F_x (4), F_y (4)] @ force = [sum F_xb, sum F_yb, M_z].
    """
    cd, sd = np.cos(delta), np.sin(delta)
    x, y = vehicle.wheel_x, vehicle.wheel_y
    mu_r = x * sd - y * cd          # d u / d r   and  d M_z / d F_x
    mv_r = x * cd + y * sd          # d v / d r   and  d M_z / d F_y
    kin = np.concatenate([
        np.stack([-cd, -sd, -mu_r], axis=-2),
        np.stack([sd, -cd, -mv_r], axis=-2),
        np.stack([cd, sd, mu_r], axis=-2)], axis=-1)
    force = np.concatenate([
        np.stack([cd, sd, mu_r], axis=-1),
        np.stack([-sd, cd, mv_r], axis=-1)], axis=-2)
    return kin, force


class Plant:
    """n vehicles of one type: parameters, state (n, NS) and the derivative for RK4.

    ``overrides`` maps names of :data:`PER_VEHICLE` to arrays of shape (n,).  Extra mass is
    sprung mass (payload).
    """

    def __init__(self, vehicle: VehicleParams, plant: PlantParams, n: int = 1,
                 overrides: dict[str, np.ndarray] | None = None) -> None:
        self.vehicle, self.plant, self.n = vehicle, plant, n
        self.tire = MagicFormula(plant.tire)
        ov = dict(overrides or {})
        unknown = set(ov) - set(PER_VEHICLE)
        if unknown:
            raise KeyError(f"unknown per-vehicle overrides: {sorted(unknown)}")

        def per(name: str, default: float) -> np.ndarray:
            value = np.asarray(ov.get(name, default), dtype=float)
            return np.broadcast_to(value, (n,)).astype(float)

        v, p = vehicle, plant
        self.mass = per("mass", v.mass)
        self.sprung_mass = v.sprung_mass + (self.mass - v.mass)
        self.yaw_inertia = per("yaw_inertia", v.yaw_inertia)
        self.roll_inertia = per("roll_inertia", v.roll_inertia)
        self.roll_stiffness = per("roll_stiffness", v.roll_stiffness)
        self.roll_damping = per("roll_damping", v.roll_damping)
        self.drag = per("drag_coefficient", v.drag_coefficient)
        self.mu_scale = per("mu_scale", 1.0)[:, None]
        self.radius = v.effective_radius
        self.h_roll = v.roll_arm
        self._build_matrices()

        # state, the RK4 stage lives in the first NS columns of the feature array
        self.y = np.zeros((n, NS))
        self.feat = np.zeros((n, NF))
        self.ys = self.feat[:, :NS]
        self.dy = np.zeros((n, NS))
        self._feat3 = self.feat[:, None, :]
        self._dy3 = self.dy[:, None, :]
        # state -> [slip velocity R omega - u, -v (8), raw pad torque k z + c omega (4)]
        self._kin = np.zeros((NS, 12))
        self._kin[OMEGA, 0:4] = np.eye(4) * self.radius
        self._kin[Z, 8:12] = np.eye(4) * p.brake_stiffness
        self._kin[OMEGA, 8:12] = np.eye(4) * p.brake_damping
        self._lin = np.zeros((n, 12))
        self.u = np.zeros((n, 4))                   # wheel-centre speed in the wheel frame, m/s
        self._force = np.zeros((8, 3))
        self.sv = self._lin[:, 0:8]                 # slip velocities [R omega - u, -v], m/s
        self._c8 = np.zeros((n, 8))                 # |u| / sigma, 1/s
        self._seff = np.zeros((n, 8))               # slip with low-speed contact damping
        tp = p.tire
        self._damp8 = np.repeat([tp.damping_long, tp.damping_lat], 4)
        # held over one step (refreshed by prepare)
        self.fz8 = np.zeros((n, 8))                 # wheel loads, twice (tire's stacked layout), N
        self.mu8 = np.ones((n, 8))                  # road friction at the wheels, twice
        self.fz, self.mu = self.fz8[:, :4], self.mu8[:, :4]
        self.road = np.zeros((n, 6))                # grade, bank (rad), mu x 4 at the wheels
        self.coef = Coefficients(*(np.zeros((n, 8)) for _ in range(6)))   # tire, per step
        self.coef.k[:] = 1.0
        self._dampc = np.zeros((n, 8))              # low-speed damping, slip per (m/s)
        self._tcap = np.zeros((n, 4))
        self._ntcap = np.zeros((n, 4))
        self._rr_gain = p.tire.rolling_resistance * self.radius
        self._rr_omega = self.radius / p.tire.rolling_speed
        self.derivative = self._make_derivative()
        self.prepare = self._make_prepare()
        self.project = self._make_project()

    def start(self, speed: float, kin: np.ndarray, force: np.ndarray, tcmd: np.ndarray,
              pcmd: np.ndarray) -> None:
        """Initial state at ``speed`` m/s straight ahead, on the road already written into
        ``self.road`` (distance 0): wheels free-rolling, lagged specific forces and roll at their
        static values on the grade and bank, motor torque and caliper pressure at their
        commands.  A car starting at rest starts in static equilibrium on its slope: each tire
        already carries its share (by load) of the gravity components along the road,
        F_x = F_z tan(theta_r), F_y = F_z tan(phi_r) / cos(theta_r), as linear-range slip, and
        the brake stiction spring carries the wheel's torque (unloaded tires would lurch)."""
        y = self.y
        grade, bank = self.road[:, 0], self.road[:, 1]
        ms_gh = self.sprung_mass * G * self.h_roll
        y[:] = 0.0
        y[:, VX] = speed
        y[:, OMEGA] = speed / self.radius
        y[:, AXF] = G * np.sin(grade)
        y[:, AYF] = G * np.sin(bank) * np.cos(grade)
        y[:, PHI] = ms_gh * np.sin(bank) / (self.roll_stiffness - ms_gh)
        y[:, TM] = tcmd
        y[:, P] = pcmd
        if speed != 0.0:
            return
        self.prepare(kin, force, np.broadcast_to(tcmd, (self.n, 4)),
                     np.broadcast_to(pcmd, (self.n, 4)))
        fx = self.fz * np.tan(grade)[:, None]
        fy = self.fz * (np.tan(bank) / np.cos(grade))[:, None]
        y[:, KAPPA] = fx / self.coef.k[:, 0:4]
        y[:, ALPHA] = fy / self.coef.k[:, 4:8]
        y[:, Z] = -(self.radius * fx - y[:, TM]) / self.plant.brake_stiffness
        np.copyto(self.ys, y)
        self.derivative()                # tire forces of this state, for the relaxation length

    # -- construction ------------------------------------------------------------------------------
    def _build_matrices(self) -> None:
        """Feature -> derivative matrix A (n, NF, NS); state -> wheel load matrix (n, NS, 4)."""
        v, p, n = self.vehicle, self.plant, self.n
        m, ms, h = self.mass, self.sprung_mass, self.h_roll
        K, C = self.roll_stiffness, self.roll_damping
        jr = self.roll_inertia + ms * h * h          # roll inertia about the roll axis
        msh = ms * h
        det = m * jr - msh * msh
        tau = p.load_lag
        A = np.zeros((n, NF, NS))
        # longitudinal, eq. (2) first line with drag C_x v_x |v_x| (erratum 5) and grade
        A[:, SFX, VX] = 1.0 / m
        A[:, DRAG, VX] = -self.drag / m
        A[:, SINGRADE, VX] = -G
        A[:, RVY, VX] = 1.0
        # lateral and roll, coupled: [m, -msh; -msh, jr] [a_y, phi''] = [rhs1, rhs2]
        for col, c1, c2 in ((VY, jr / det, msh / det), (PHID, msh / det, m / det)):
            A[:, SFY, col] = c1
            A[:, GLAT, col] = -m * G * c1
            A[:, PHI, col] = -K * c2
            A[:, PHID, col] = -C * c2
            A[:, SINROLL, col] = ms * G * h * c2
        A[:, RVX, VY] = -1.0
        A[:, MZ, R] = 1.0 / self.yaw_inertia
        A[:, PHID, PHI] = 1.0
        A[:, VX, S] = 1.0
        A[:, SFX, AXF] = 1.0 / (m * tau)
        A[:, DRAG, AXF] = -self.drag / (m * tau)
        A[:, AXF, AXF] = -1.0 / tau
        A[:, SFY, AYF] = 1.0 / (m * tau)
        A[:, AYF, AYF] = -1.0 / tau
        J, Rw = v.wheel_inertia, v.effective_radius
        for i in range(4):
            w, tm, pp, z = 8 + i, 20 + i, 24 + i, 28 + i
            A[:, tm, w] = 1.0 / J
            A[:, FXW.start + i, w] = -Rw / J
            A[:, TB.start + i, w] = -1.0 / J
            A[:, RR.start + i, w] = -1.0 / J
            A[:, TCMD.start + i, tm] = 1.0 / p.motor_lag
            A[:, tm, tm] = -1.0 / p.motor_lag
            A[:, PCMD.start + i, pp] = 1.0 / p.brake_lag
            A[:, pp, pp] = -1.0 / p.brake_lag
            A[:, w, z] = 1.0
            # slip relaxation, Pacejka 2006 eq. 7.9: dkappa'/dt = (R omega - u - |u| kappa')/sigma
            # (the R omega / sigma and (-u, -v) / sigma entries are set per step by prepare)
            A[:, CSLIP.start + i, 12 + i] = -1.0
            A[:, CSLIP.start + 4 + i, 16 + i] = -1.0
        self.A = A
        # wheel loads: static part times cos(grade) cos(bank), plus the dynamic part (state @ Fzm)
        L = v.wheelbase
        share = np.array([v.l_rear, v.l_rear, v.l_front, v.l_front]) / L
        self.fz_static = (m * G / 2)[:, None] * share
        side = np.array([1.0, -1.0, 1.0, -1.0])
        track = np.array([v.track_front, v.track_front, v.track_rear, v.track_rear])
        lam = np.array([p.roll_stiffness_front] * 2 + [1.0 - p.roll_stiffness_front] * 2)
        mu_wheel = (m - ms)[:, None] / 4.0                   # unsprung mass per wheel
        h_rc, h_u = v.roll_centre_height, v.effective_radius
        Fzm = np.zeros((n, NS, 4))
        Fzm[:, AXF, :] = (m * v.cog_height / (2 * L))[:, None] * np.array([-1, -1, 1, 1.0])
        Fzm[:, AYF, :] = -side * ((ms[:, None] * share * h_rc + 2 * mu_wheel * h_u) / track)
        Fzm[:, PHI, :] = -side * lam / track * K[:, None]
        Fzm[:, PHID, :] = -side * lam / track * C[:, None]
        self.Fzm = np.concatenate([Fzm, Fzm], axis=2)              # (n, NS, 8), twice
        self.fz_static = np.concatenate([self.fz_static, self.fz_static], axis=1)
        self.pitch_gain = ms * p.pitch_arm / p.pitch_stiffness     # rad per m/s^2, nose up

    # -- per step ----------------------------------------------------------------------------------
    def _make_prepare(self):
        """``prepare(kin, force, tcmd, pcmd, slow)``: refresh what is held over one step from
        ``self.road`` (n, 6) [grade, bank, mu x 4] (rad, -; written by the caller), ``kin`` and
        ``force`` of :func:`wheel_matrices` for this step's steering, ``tcmd`` (n, 4) N m motor
        command, ``pcmd`` (n, 4) Pa brake command.  With ``slow`` (once per sensor sample, and
        on the first call) also the slowly varying terms: gravity components of grade and bank,
        drag, the low-speed damping fade and the relaxation lengths.  Arrays and ufuncs
        bound once; constants are full arrays of the operands' shape (numpy is fastest on equal
        shapes)."""
        f, y, n = self.feat, self.y, self.n

        def full(value, width):
            return np.array(np.broadcast_to(value, (n, width)), dtype=float)

        road_h, fz8, u = self.road, self.fz8, self.u
        grade, bank, mu_road = road_h[:, 0:1], road_h[:, 1:2], road_h[:, 2:6]
        mu_a, mu_b = self.mu8[:, :4], self.mu8[:, 4:]
        c1, c2, c3 = np.zeros((n, 1)), np.zeros((n, 1)), np.zeros((n, 1))
        sing, glat = f[:, SINGRADE:SINGRADE + 1], f[:, GLAT:GLAT + 1]
        kin_sv, force_h, mu_scale = self._kin[0:3, 0:8], self._force, full(self.mu_scale, 4)
        a_relax = self.A[:, 0:3, SLIP]
        shared = bool(np.all(self.Fzm == self.Fzm[:1]))
        fzm, fzm2, fzd = self.Fzm, np.ascontiguousarray(self.Fzm[0]), np.zeros((n, 8))
        y3, fzd3 = y[:, None, :], fzd[:, None, :]
        fz_static, zero8 = self.fz_static, np.zeros((n, 8))
        coefficients = self.tire.bind_coefficients(fz8, self.mu8, self.coef)
        dampc, fade, t4 = self._dampc, np.zeros((n, 4)), np.zeros((n, 4))
        damp8, k8 = full(self._damp8, 8), self.coef.k
        inv_vlow = full(-1.0 / self.plant.tire.low_speed, 4)
        one4, zero4 = full(1.0, 4), full(0.0, 4)
        c8 = self._c8
        tp = self.plant.tire
        sigma0 = full(np.repeat([tp.relaxation_long, tp.relaxation_lat], 4), 8)
        sig_floor, inv_rate = full(tp.relaxation_min, 8), full(1.0 / tp.relaxation_rate, 4)
        f8_last, y_slip, k8c = f[:, F8], y[:, SLIP], self.coef.k
        fs, ks, smin, inv_sig, one8 = (np.zeros((n, 8)) for _ in range(5))
        one8[:] = 1.0
        tiny, au4, radius4 = full(1e-6, 8), np.zeros((n, 4)), full(self.radius, 4)
        inv_sig3 = inv_sig[:, None, :]
        a0 = self.A[:, OMEGA.start, SLIP.start:]            # A[:, 8 + i, 12 + i], i = 0..3
        a_diag = np.lib.stride_tricks.as_strided(
            a0, shape=(n, 4), strides=(self.A.strides[0], self.A.strides[1] + self.A.strides[2]))
        y_vel, u_kin = y[:, 0:3], np.zeros((3, 4))
        vx, drag = y[:, VX:VX + 1], f[:, DRAG:DRAG + 1]
        rr, rr_gain, w_rr = f[:, RR], full(self._rr_gain, 4), full(self._rr_omega, 4)
        omega, pres, tcmd_h, pcmd_h = y[:, OMEGA], y[:, P], f[:, TCMD], f[:, PCMD]
        pm = self.plant
        tmax, pmax, eps = full(pm.motor_max_torque, 4), full(pm.motor_max_power, 4), full(1e-3, 4)
        lim, nlim = np.zeros((n, 4)), np.zeros((n, 4))
        tcap, ntcap, gain = self._tcap, self._ntcap, full(self.vehicle.brake_gain, 4)
        mul, add, div, mm, dot, copyto = (np.multiply, np.add, np.divide, np.matmul, np.dot,
                                          np.copyto)
        absolute, sin, cos, minimum, maximum, negative, tanh = (
            np.abs, np.sin, np.cos, np.minimum, np.maximum, np.negative, np.tanh)

        def prepare(kin, force, tcmd, pcmd, slow: bool = True) -> None:
            if slow:                                 # slowly varying: once per sensor sample
                sin(grade, sing)
                cos(grade, c1)
                sin(bank, c2)
                mul(c1, c2, glat)                    # cos(theta_r) sin(phi_r)
                cos(bank, c3)
                mul(c1, c3, c3)                      # cos(theta_r) cos(phi_r)
                absolute(vx, drag)
                mul(drag, vx, drag)                  # v_x |v_x| (erratum 5)
            copyto(kin_sv, kin[:, 0:8])
            copyto(force_h, force)
            mul(mu_road, mu_scale, mu_a)
            copyto(mu_b, mu_a)
            if shared:                               # load transfer from the lagged specific
                dot(y, fzm2, fzd)                    # forces and the roll moment
            else:
                mm(y3, fzm, fzd3)
            mul(fz_static, c3, fz8)
            add(fz8, fzd, fz8)
            maximum(fz8, zero8, out=fz8)
            coefficients()
            copyto(u_kin, kin[:, 8:12])
            dot(y_vel, u_kin, u)                     # wheel-centre speed u
            absolute(u, au4)
            copyto(fade, au4)
            if slow:
                mul(f8_last, y_slip, fs)             # relaxation length sigma0 F / (K s): the
                add(fs, tiny, fs)                    # secant of the force curve (1 in the
                mul(y_slip, y_slip, ks)              # linear range, small when sliding)
                mul(ks, k8c, ks)
                add(ks, tiny, ks)
                div(fs, ks, fs)
                minimum(fs, one8, out=fs)
                mul(fs, sigma0, fs)
                mul(au4, inv_rate, smin[:, :4])
                copyto(smin[:, 4:], smin[:, :4])
                maximum(smin, sig_floor, out=smin)
                maximum(fs, smin, out=fs)            # floor: sigma_min and |u| / rate_max
                div(one8, fs, inv_sig)
            mul(au4, inv_sig[:, :4], c8[:, :4])
            mul(au4, inv_sig[:, 4:], c8[:, 4:])      # |u| / sigma
            mul(kin_sv, inv_sig3, a_relax)           # (-u, -v) / sigma in the slip rows
            mul(inv_sig[:, :4], radius4, a_diag)     # R omega / sigma
            if slow:
                mul(fade, inv_vlow, fade)
                add(fade, one4, fade)
                maximum(fade, zero4, out=fade)       # low-speed damping fade
                div(damp8, k8, dampc)
                mul(dampc[:, :4], fade, dampc[:, :4])
                mul(dampc[:, 4:], fade, dampc[:, 4:])
            mul(omega, w_rr, t4)
            tanh(t4, t4)
            mul(t4, fz8[:, :4], rr)
            mul(rr, rr_gain, rr)                     # f_r R F_z tanh(R omega / v_rr)
            absolute(omega, lim)
            add(lim, eps, lim)
            div(pmax, lim, lim)
            minimum(lim, tmax, out=lim)                  # torque and power limit
            negative(lim, nlim)
            minimum(tcmd, lim, out=tcmd_h)
            maximum(tcmd_h, nlim, out=tcmd_h)
            copyto(pcmd_h, pcmd)
            mul(pres, gain, tcap)                    # brake capacity brake_gain * p
            negative(tcap, ntcap)

        return prepare

    def _make_project(self):
        """After a step: the stiction deflection stays within the brake capacity |z| <= T/k."""
        z, tcap, ntcap = self.y[:, Z], self._tcap, self._ntcap
        inv_k = 1.0 / self.plant.brake_stiffness
        zmax, zmin = np.zeros_like(tcap), np.zeros_like(tcap)
        mul, minimum, maximum = np.multiply, np.minimum, np.maximum

        def project() -> None:
            mul(tcap, inv_k, zmax)
            mul(ntcap, inv_k, zmin)
            minimum(z, zmax, out=z)
            maximum(z, zmin, out=z)

        return project

    # -- per RK4 stage -----------------------------------------------------------------------------
    def _make_derivative(self):
        """``derivative()``: d(state)/dt (n, NS) into ``self.dy`` for the stage state in
        ``self.ys``.  Arrays, views and ufuncs bound once (closure locals are the fastest
        lookups in CPython; at N = 1 the step is bound by call overhead, not arithmetic)."""
        f, ys, sv, dy, lin = self.feat, self.ys, self.sv, self.dy, self._lin
        kin, force, A, feat3, dy3 = self._kin, self._force, self.A, self._feat3, self._dy3
        slip = ys[:, SLIP]
        seff, dampc, c8, cslip = self._seff, self._dampc, self._c8, f[:, CSLIP]
        f8, sums = f[:, F8], f[:, SFX:SFX + 3]
        r, vxy, phi = ys[:, R:R + 1], ys[:, VX:VY + 1], ys[:, PHI:PHI + 1]
        rv, sinroll = f[:, RVX:RVY + 1], f[:, SINROLL:SINROLL + 1]
        tb, tb_raw = f[:, TB], lin[:, 8:12]
        bank = self.road[:, 1:2]                 # held over the step, like the road
        tcap, ntcap = self._tcap, self._ntcap
        tire = self.tire.bind(seff, self.coef, f8)
        mul, add, mm, dot = np.multiply, np.add, np.matmul, np.dot
        sum_forces = dot if sums.flags.c_contiguous else mm  # np.dot is quicker, needs C out
        shared = self.n == 1                     # one vehicle: np.dot on the (73, 32) matrix
        A2 = A[0]                                # a view: prepare updates the slip columns
        sin, minimum, maximum = np.sin, np.minimum, np.maximum

        def derivative() -> np.ndarray:
            dot(ys, kin, lin)                        # slip velocities, raw pad torque k z + c omega
            mul(sv, dampc, seff)
            add(seff, slip, seff)                    # slip with low-speed contact damping
            mul(c8, slip, cslip)                     # |u| slip / sigma (relaxation decay)
            tire()                                   # MF forces in the wheel frames
            sum_forces(f8, force, sums)              # sum F_xb, sum F_yb, M_z
            mul(r, vxy, rv)                          # r v_x, r v_y
            add(phi, bank, sinroll)
            sin(sinroll, sinroll)                    # sin(phi + phi_r)
            minimum(tb_raw, tcap, out=tb)
            maximum(tb, ntcap, out=tb)               # elasto-plastic pad friction
            if shared:                               # the whole right-hand side, linear in features
                dot(f, A2, dy)
            else:
                mm(feat3, A, dy3)
            return dy

        return derivative
