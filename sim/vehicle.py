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

Speed: the right-hand side is linear in a feature vector (the state plus a few nonlinear terms,
:mod:`sim.layout`), so one product with a constant matrix A assembles it; the kernels are
compiled (:mod:`sim.plant_rhs`).  Quantities that move slowly within one 1 ms step are held
over the four RK4 stages and refreshed by :meth:`Plant.prepare`: the road (grade, bank, mu at
each wheel), the steering angles, the F_z-dependent tire coefficients (F_z moves through the
20 ms load lag), the brake capacity, the wheel-centre speed |u| in the slip relaxation, the
rolling resistance and the motor torque/power limit.  Slower still, refreshed once per 10 ms
sensor sample: the gravity components of grade and bank (the car moves 0.3 m in 10 ms at
30 m/s), the drag C_x v_x |v_x| (changes < 0.1 % in 10 ms), the low-speed damping fade and the
slip-dependent relaxation lengths.
The mechanical states (velocities, roll, wheel speeds, slips, torques, brake stiction) are
otherwise integrated by plain RK4.
"""

from __future__ import annotations

import numpy as np

from estimator.conventions import G
from estimator.jit import bind
from estimator.vehicle_config import VehicleParams
from sim import layout as L
from sim.plant_params import PlantParams
from sim.plant_rhs import PlantArrays, derivative_into, prepare_into
from sim.tire import Coefficients, MagicFormula

PER_VEHICLE = ("mass", "yaw_inertia", "roll_inertia", "roll_stiffness", "roll_damping",
               "drag_coefficient", "mu_scale", "cornering_scale")
"""Names of the vehicle quantities :class:`Plant` accepts as per-vehicle overrides (shape (n,)):
``mu_scale`` multiplies the road friction at every wheel, ``cornering_scale`` the Magic-Formula
cornering stiffness K_y of every tire (another tire or inflation pressure; the peak lateral
force mu F_z stays, so the tire saturates at a slip angle ~1/cornering_scale as large)."""


def road_wheel_angles(swa: np.ndarray, vehicle: VehicleParams, ackermann: float) -> np.ndarray:
    """Road-wheel angles (..., 4) rad from the steering-wheel angle (...,) rad.

    Mean front angle swa / steering_ratio; the inner wheel turns more by ``ackermann`` times the
    full-Ackermann difference, tan(delta_in/out) = L tan(delta) / (L -/+ b/2 tan(delta)).
    """
    d = np.asarray(swa, dtype=float) / vehicle.steering_ratio
    wb, hb = vehicle.wheelbase, vehicle.track_front / 2
    t = np.tan(d)
    left = np.arctan2(wb * t, wb - hb * t)
    right = np.arctan2(wb * t, wb + hb * t)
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
        self.cornering_scale = per("cornering_scale", 1.0)
        self.radius = v.effective_radius
        self.h_roll = v.roll_arm
        self._build_matrices()

        # state, the RK4 stage lives in the first NS columns of the feature array
        self.y = np.zeros((n, L.NS))
        self.feat = np.zeros((n, L.NF))
        self.ys = self.feat[:, :L.NS]
        self.u = np.zeros((n, 4))                   # wheel-centre speed in the wheel frame, m/s
        lin = np.zeros((n, 12))
        self.sv = lin[:, 0:8]                       # slip velocities [R omega - u, -v], m/s
        # held over one step (refreshed by prepare)
        self.fz8 = np.zeros((n, 8))                 # wheel loads, twice (tire's stacked layout), N
        self.mu8 = np.ones((n, 8))                  # road friction at the wheels, twice
        self.fz, self.mu = self.fz8[:, :4], self.mu8[:, :4]
        self.road = np.zeros((n, 6))                # grade, bank (rad), mu x 4 at the wheels
        self.coef = Coefficients(*(np.zeros((n, 8)) for _ in range(6)))   # tire, per step
        self.coef.k[:] = 1.0
        tp = p.tire

        def per_wheel(value) -> np.ndarray:
            return np.array(np.broadcast_to(np.asarray(value, dtype=float), (4,)))

        self.arrays = PlantArrays(
            y=self.y, feat=self.feat, dy=np.zeros((n, L.NS)), acc=np.zeros((n, L.NS)), A=self.A,
            lin=lin, u=self.u, seff=np.zeros((n, 8)), c8=np.zeros((n, 8)),
            dampc=np.zeros((n, 8)), inv_sig=np.zeros((n, 8)), fz8=self.fz8, mu8=self.mu8,
            road=self.road, cos_gb=np.zeros(n), tcap=np.zeros((n, 4)), ntcap=np.zeros((n, 4)),
            coef=self.coef, kin=np.zeros((3, 12)), force=np.zeros((8, 3)),
            tcmd=np.zeros((n, 4)), pcmd=np.zeros((n, 4)), fzm=self.Fzm,
            fz_static=self.fz_static, mu_scale=np.ascontiguousarray(self.mu_scale[:, 0]),
            cornering_scale=self.cornering_scale,
            tire=self.tire.constants,
            damp8=np.repeat([tp.damping_long, tp.damping_lat], 4).astype(float),
            sigma0=np.repeat([tp.relaxation_long, tp.relaxation_lat], 4).astype(float),
            radius=float(self.radius), brake_k=float(p.brake_stiffness),
            brake_c=float(p.brake_damping), brake_gain=per_wheel(v.brake_gain),
            inv_vlow=-1.0 / tp.low_speed, sig_floor=float(tp.relaxation_min),
            inv_rate=1.0 / tp.relaxation_rate, rr_gain=tp.rolling_resistance * self.radius,
            rr_omega=self.radius / tp.rolling_speed, tmax=per_wheel(p.motor_max_torque),
            pmax=per_wheel(p.motor_max_power))
        a = self.arrays
        self.derivative = bind(derivative_into, a)
        """``derivative()``: d(state)/dt (n, NS) into ``arrays.dy`` for the stage state in
        ``self.ys`` (it also leaves the tire forces and slip velocities of that state)."""
        self._prepare = {slow: bind(prepare_into, a, slow) for slow in (True, False)}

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
        y[:, L.VX] = speed
        y[:, L.OMEGA] = speed / self.radius
        y[:, L.AXF] = G * np.sin(grade)
        y[:, L.AYF] = G * np.sin(bank) * np.cos(grade)
        y[:, L.PHI] = ms_gh * np.sin(bank) / (self.roll_stiffness - ms_gh)
        y[:, L.TM] = tcmd
        y[:, L.P] = pcmd
        if speed != 0.0:
            return
        self.prepare(kin, force, np.broadcast_to(tcmd, (self.n, 4)),
                     np.broadcast_to(pcmd, (self.n, 4)))
        fx = self.fz * np.tan(grade)[:, None]
        fy = self.fz * (np.tan(bank) / np.cos(grade))[:, None]
        y[:, L.KAPPA] = fx / self.coef.k[:, 0:4]
        y[:, L.ALPHA] = fy / self.coef.k[:, 4:8]
        y[:, L.Z] = -(self.radius * fx - y[:, L.TM]) / self.plant.brake_stiffness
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
        A = np.zeros((n, L.NF, L.NS))
        # longitudinal, eq. (2) first line with drag C_x v_x |v_x| (erratum 5) and grade
        A[:, L.SFX, L.VX] = 1.0 / m
        A[:, L.DRAG, L.VX] = -self.drag / m
        A[:, L.SINGRADE, L.VX] = -G
        A[:, L.RVY, L.VX] = 1.0
        # lateral and roll, coupled: [m, -msh; -msh, jr] [a_y, phi''] = [rhs1, rhs2]
        for col, c1, c2 in ((L.VY, jr / det, msh / det), (L.PHID, msh / det, m / det)):
            A[:, L.SFY, col] = c1
            A[:, L.GLAT, col] = -m * G * c1
            A[:, L.PHI, col] = -K * c2
            A[:, L.PHID, col] = -C * c2
            A[:, L.SINROLL, col] = ms * G * h * c2
        A[:, L.RVX, L.VY] = -1.0
        A[:, L.MZ, L.R] = 1.0 / self.yaw_inertia
        A[:, L.PHID, L.PHI] = 1.0
        A[:, L.VX, L.S] = 1.0
        A[:, L.SFX, L.AXF] = 1.0 / (m * tau)
        A[:, L.DRAG, L.AXF] = -self.drag / (m * tau)
        A[:, L.AXF, L.AXF] = -1.0 / tau
        A[:, L.SFY, L.AYF] = 1.0 / (m * tau)
        A[:, L.AYF, L.AYF] = -1.0 / tau
        J, Rw = v.wheel_inertia, v.effective_radius
        for i in range(4):
            w, tm, pp, z = 8 + i, 20 + i, 24 + i, 28 + i
            A[:, tm, w] = 1.0 / J
            A[:, L.FXW.start + i, w] = -Rw / J
            A[:, L.TB.start + i, w] = -1.0 / J
            A[:, L.RR.start + i, w] = -1.0 / J
            A[:, L.TCMD.start + i, tm] = 1.0 / p.motor_lag
            A[:, tm, tm] = -1.0 / p.motor_lag
            A[:, L.PCMD.start + i, pp] = 1.0 / p.brake_lag
            A[:, pp, pp] = -1.0 / p.brake_lag
            A[:, w, z] = 1.0
            # slip relaxation, Pacejka 2006 eq. 7.9: dkappa'/dt = (R omega - u - |u| kappa')/sigma
            # (the R omega / sigma and (-u, -v) / sigma entries are set per step by prepare)
            A[:, L.CSLIP.start + i, 12 + i] = -1.0
            A[:, L.CSLIP.start + 4 + i, 16 + i] = -1.0
        self.A = A
        # wheel loads: static part times cos(grade) cos(bank), plus the dynamic part (state @ Fzm)
        wb = v.wheelbase
        share = np.array([v.l_rear, v.l_rear, v.l_front, v.l_front]) / wb
        self.fz_static = (m * G / 2)[:, None] * share
        side = np.array([1.0, -1.0, 1.0, -1.0])
        track = np.array([v.track_front, v.track_front, v.track_rear, v.track_rear])
        lam = np.array([p.roll_stiffness_front] * 2 + [1.0 - p.roll_stiffness_front] * 2)
        mu_wheel = (m - ms)[:, None] / 4.0                   # unsprung mass per wheel
        h_rc, h_u = v.roll_centre_height, v.effective_radius
        Fzm = np.zeros((n, L.NS, 4))
        Fzm[:, L.AXF, :] = (m * v.cog_height / (2 * wb))[:, None] * np.array([-1, -1, 1, 1.0])
        Fzm[:, L.AYF, :] = -side * ((ms[:, None] * share * h_rc + 2 * mu_wheel * h_u) / track)
        Fzm[:, L.PHI, :] = -side * lam / track * K[:, None]
        Fzm[:, L.PHID, :] = -side * lam / track * C[:, None]
        self.Fzm = np.concatenate([Fzm, Fzm], axis=2)              # (n, NS, 8), twice
        self.fz_static = np.concatenate([self.fz_static, self.fz_static], axis=1)
        self.pitch_gain = ms * p.pitch_arm / p.pitch_stiffness     # rad per m/s^2, nose up

    # -- per step ----------------------------------------------------------------------------------
    def prepare(self, kin: np.ndarray, force: np.ndarray, tcmd: np.ndarray, pcmd: np.ndarray,
                slow: bool = True) -> None:
        """Refresh what is held over one step from ``self.road`` (n, 6) [grade, bank, mu x 4]
        (rad, -; written by the caller), ``kin`` (3, 12) and ``force`` (8, 3) of
        :func:`wheel_matrices` for this step's steering, ``tcmd`` (n, 4) or (4,) N m motor
        command, ``pcmd`` (n, 4) or (4,) Pa brake command: the road friction, the wheel loads
        and tire coefficients, the wheel-centre speed in the slip relaxation, the rolling
        resistance, the motor torque/power limit and the brake capacity.  With ``slow`` (once
        per sensor sample, and on the first call) also the slowly varying terms: gravity
        components of grade and bank, drag, the low-speed damping fade and the relaxation
        lengths (:func:`sim.plant_rhs.prepare_into`)."""
        a = self.arrays
        np.copyto(a.kin, kin)
        np.copyto(a.force, force)
        np.copyto(a.tcmd, tcmd)
        np.copyto(a.pcmd, pcmd)
        self._prepare[bool(slow)]()
