"""Gains derived from the vehicle and the step (estimator.gain_rules, issue 13 item 1).

The saloon at 100 Hz gets the gains it was tuned with; an explicit gain is an override; any
drawn passenger car or light truck at 50-1000 Hz loads in every mode with stable discrete loops
(bounds and eigenvalues for many cars; a short run of the facade on the real plant for a few).
"""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from estimator.conventions import G
from estimator.errors import ConfigError
from estimator.facade import INPUTS, Estimator
from estimator.gain_rules import AUTO, resolve
from estimator.observer_config import DEFAULT_OBSERVER, load_observer_config
from estimator.observers import grade_loop
from estimator.variants import VARIANTS
from estimator.vehicle_config import load_vehicle
from estimator.yamlfile import read_yaml
from sim.plant_params import load_plant
from sim.run import simulate_batch

SALOON = load_vehicle()

SALOON_100_HZ = {
    "paper": {"wheel_force.l": 10.0, "wheel_force.rho": 3000.0, "wheel_force.eta": 40.0,
              "wheel_force.filter_time": 0.01, "roll.poles": [-8.0, -10.0],
              "velocity.l_y": 0.05, "velocity.rho_y": 0.005, "velocity.l_r": 70.0},
    "fused": {"base.wheel_force.l": 10.0, "base.wheel_force.rho": 3000.0,
              "base.wheel_force.eta": 40.0, "base.wheel_force.filter_time": 0.02,
              "base.roll.poles": [-8.0, -10.0], "base.velocity.l_y": 1.0,
              "base.velocity.rho_y": 0.02, "base.velocity.l_r": 100.0},
    "wheel": {"tau_roll": 0.5, "tau_force": 0.05},
    "ekf": {"q_fx": 5000.0, "q_fy": 10000.0},
}
"""The gains config/observer.yaml gave the saloon as numbers before the rules."""


@pytest.mark.parametrize("mode", tuple(VARIANTS))
def test_the_saloon_at_100_hz_and_1_khz_gets_the_gains_it_was_tuned_with(mode):
    for dt in (0.01, 0.001):
        cfg = load_observer_config(vehicle=SALOON, mode=mode, dt=dt)
        got = {r.key: r.value for r in cfg.rules[mode]}
        assert got == SALOON_100_HZ[mode]
        assert all(r.derived for r in cfg.rules[mode])     # the shipped file says auto


def _mode_section(mode: str) -> dict:
    return read_yaml(DEFAULT_OBSERVER).raw(mode)


def test_a_number_is_an_override_and_a_missing_key_is_derived():
    sec = _mode_section("paper")
    sec["wheel_force"]["l"] = 12.5
    del sec["wheel_force"]["filter_time"]
    filled, rules = resolve("paper", sec, SALOON, 0.01, "obs.yaml")
    by_key = {r.key: r for r in rules}
    assert filled["wheel_force"]["l"] == 12.5 and not by_key["wheel_force.l"].derived
    assert filled["wheel_force"]["filter_time"] == 0.00971   # 0.85/K_w, K_w = 12.5 + 3000/40
    assert by_key["wheel_force.filter_time"].derived
    assert sec["wheel_force"]["l"] == 12.5 and "filter_time" not in sec["wheel_force"]  # not edited
    margins = [b.margin for b in by_key["wheel_force.eta"].bounds]
    assert margins == pytest.approx([1 - 75 * 0.01 / 2, 1 - (12.5 + 75) * 0.01 / 2])


def test_auto_on_a_key_without_rule_names_file_and_key():
    sec = _mode_section("fused")
    sec["road"]["mu_max"] = AUTO
    with pytest.raises(ConfigError) as info:
        resolve("fused", sec, SALOON, 0.01, "obs.yaml")
    assert (info.value.file, info.value.key) == ("obs.yaml", "fused.road.mu_max")
    assert "no rule" in info.value.problem


def test_a_light_stiff_car_that_failed_the_shipped_gains_now_loads():
    """Issue 13: a lighter car failed fused's lateral check at 100 Hz (gain*dt 2.58)."""
    light = dataclasses.replace(SALOON, mass=1250.0, sprung_mass=1100.0,
                                cornering_stiffness=SALOON.cornering_stiffness * 1.0)
    cfg = load_observer_config(vehicle=light)
    rule = {r.key: r for r in cfg.rules["fused"]}["base.velocity.rho_y"]
    (lateral,) = rule.bounds
    assert 1.2 * 290000.0 / (1250.0 * 1.0) * 0.01 > 2.0     # the former gains: unstable
    assert 0.0 < lateral.margin and lateral.value <= 1.9 * 1.01


# --- drawn vehicles ----------------------------------------------------------------------------

@st.composite
def vehicles(draw):
    """A passenger car or light truck with consistent parameters (SI units)."""
    u = lambda lo, hi: draw(st.floats(lo, hi))  # noqa: E731
    mass, wheelbase, h = u(800.0, 3500.0), u(2.0, 3.5), u(0.4, 0.9)
    front = u(0.42, 0.60)                          # static front load share
    track = u(1.30, 1.75)
    m_s = mass * u(0.84, 0.92)
    rc = u(0.05, 0.15)
    h_s = h + 0.04
    arm = h_s - rc
    gradient = math.radians(u(2.5, 7.0))           # roll per g
    k_roll = m_s * G * arm * (1.0 + 1.0 / gradient)
    j_x = 0.2 * m_s * track ** 2 * u(0.8, 1.25)
    zeta = u(0.25, 0.5)
    c_roll = zeta * 2.0 * math.sqrt((k_roll - m_s * G * arm) * (j_x + m_s * arm ** 2))
    l_f, l_r = wheelbase * (1.0 - front), wheelbase * front
    radius = u(0.28, 0.40)
    j_w = 1.25 * (radius / 0.315) ** 2 * u(0.6, 1.6)
    load = np.array([front, front, 1 - front, 1 - front]) * mass * G / 2.0
    kx, ky = u(14.0, 20.0), u(11.0, 16.0)
    c_alpha = load * np.array([ky, ky, ky * u(1.2, 1.5), 0.0])
    c_alpha[3] = c_alpha[2]
    brake = np.array([2.5e-4, 2.5e-4, 1.4e-4, 1.4e-4]) * mass * radius / (1830.0 * 0.315)
    return dataclasses.replace(
        SALOON, mass=mass, sprung_mass=m_s, yaw_inertia=u(0.75, 1.0) * mass * l_f * l_r,
        roll_inertia=j_x, l_front=l_f, l_rear=l_r, track_front=track, track_rear=track,
        cog_height=h, roll_centre_height=rc, sprung_cog_height=h_s, roll_stiffness=k_roll,
        roll_damping=c_roll, wheel_inertia=j_w, effective_radius=radius,
        long_stiffness=load * kx, cornering_stiffness=c_alpha, brake_gain=brake,
        drag_coefficient=u(0.3, 0.6), steering_ratio=u(13.0, 18.0), source="drawn")


RATES = st.sampled_from([50.0, 100.0, 200.0, 500.0, 1000.0]) | st.floats(50.0, 1000.0)


def _spectral_radius(a: np.ndarray) -> float:
    return float(max(abs(np.linalg.eigvals(a))))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(vehicle=vehicles(), rate=RATES)
def test_every_mode_is_accepted_and_its_discrete_loops_are_stable(vehicle, rate):
    dt = 1.0 / rate
    configs = {mode: load_observer_config(vehicle=vehicle, mode=mode, dt=dt)  # the checks
               for mode in VARIANTS}
    for mode, cfg in configs.items():
        for rule in cfg.rules[mode]:
            assert all(b.margin > 0.0 for b in rule.bounds), (mode, rule)
    for mode in ("paper", "fused"):
        g = configs[mode].mode_gains
        chain = getattr(g, "base", g)
        wf, vel, roll = chain.wheel_force, chain.velocity, chain.roll
        # linearised error loops near e = 0 under explicit Euler: |1 - k dt| < 1
        for k in (wf.l + wf.rho / wf.eta, vel.l_r + vel.rho_r / vel.eta_r,
                  (vel.l_y + vel.rho_y / vel.eta_y) * float(sum(vehicle.cornering_stiffness))
                  / (vehicle.mass * chain.v_min)):
            assert abs(1.0 - k * dt) < 1.0
        # eq. (14)'s error dynamics e' = [[0, -k_phi], [-K/J_x, -k_varphi]] e, Euler-discrete
        a = np.array([[0.0, -roll.k_phi],
                      [-vehicle.roll_stiffness / vehicle.roll_inertia, -roll.k_varphi]])
        assert _spectral_radius(np.eye(2) + dt * a) < 1.0
    fused = configs["fused"].mode_gains
    for boost in (1.0, grade_loop.BOOST):          # s^3 + k_v s^2 + k_grade s + k_rate
        kv, kg, kr = fused.k_v * boost, fused.k_grade * boost ** 2, fused.k_rate * boost ** 3
        a = np.array([[-kv, -kg, -kr], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
        assert _spectral_radius(np.eye(3) + dt * a) < 1.0


def _plant_for(vehicle):
    """sim/plant.yaml's plant carrying ``vehicle``: the tire's nominal load and stiffness
    coefficients follow the vehicle's static loads and stiffnesses (3 % above, as the
    reference cars), the actuators and contact springs scale with mass and radius."""
    saloon = load_plant()
    load = vehicle.mass * G / 2.0 * np.array([vehicle.l_rear, vehicle.l_rear, vehicle.l_front,
                                              vehicle.l_front]) / vehicle.wheelbase
    scale_m, scale_r = vehicle.mass / 1830.0, vehicle.effective_radius / 0.315
    tire = dataclasses.replace(
        saloon.tire, fz0=load, pkx1=1.03 * vehicle.long_stiffness / load,
        pky1=1.03 * vehicle.cornering_stiffness / (0.8 * load),
        damping_long=saloon.tire.damping_long * scale_m,
        damping_lat=saloon.tire.damping_lat * scale_m)
    return dataclasses.replace(
        saloon, tire=tire, pitch_stiffness=saloon.pitch_stiffness * scale_m,
        motor_max_torque=saloon.motor_max_torque * scale_m * scale_r,
        motor_max_power=saloon.motor_max_power * scale_m,
        brake_stiffness=saloon.brake_stiffness * scale_m * scale_r ** 2,
        brake_damping=saloon.brake_damping * scale_m * scale_r ** 2)


@settings(max_examples=3, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(vehicle=vehicles(), stride=st.sampled_from([1, 2]))
def test_drawn_cars_run_every_mode_on_the_real_plant(vehicle, stride):
    """A drawn car through 5 s of the slalom on the plant, sampled at 100 Hz or 50 Hz
    (``stride``): every mode's estimate stays bounded and near the truth."""
    from sim.maneuver import load_maneuver

    man = dataclasses.replace(load_maneuver("paper_slalom"), duration=5.0)
    sim = simulate_batch(man, [0], vehicle=vehicle, plant=_plant_for(vehicle))
    dt = stride / 100.0
    t = sim.truth["t"][0] if sim.truth["t"].ndim == 2 else sim.truth["t"]
    keep = slice(None, None, stride)
    settled = t[keep] > 2.0
    for mode in VARIANTS:
        est = Estimator(vehicle, load_observer_config(vehicle=vehicle, mode=mode, dt=dt), 1)
        vx, roll = [], []
        for k in range(0, len(t), stride):
            for name, _ in INPUTS:
                getattr(est.inputs, name)[...] = sim.sensors[name][:, k]
            est.step()
            vx.append(float(est.outputs.vx[0]))
            roll.append(float(est.outputs.roll[0]))
        vx_err = np.asarray(vx)[settled] - sim.truth["vx"][0][keep][settled]
        roll_err = np.asarray(roll)[settled] - sim.truth["roll"][0][keep][settled]
        assert np.all(np.isfinite(vx_err)) and np.all(np.isfinite(roll_err)), mode
        assert np.sqrt(np.mean(vx_err ** 2)) < 2.0, (mode, vehicle)
        assert np.sqrt(np.mean(roll_err ** 2)) < math.radians(1.0), (mode, vehicle)


def test_a_derived_boundary_layer_keeps_an_overridden_luenberger_gain_under_the_cap():
    sec = _mode_section("paper")
    sec["wheel_force"]["l"] = 150.0
    filled, _ = resolve("paper", sec, SALOON, 0.01, "obs.yaml")
    wf = filled["wheel_force"]
    assert wf["eta"] == 75.0                                  # 3000/(1.9/0.01 - 150)
    assert (wf["l"] + wf["rho"] / wf["eta"]) * 0.01 == pytest.approx(1.9)
    g = load_observer_config(vehicle=SALOON, mode="paper").mode_gains.wheel_force
    assert (g.l, g.eta) == (10.0, 40.0)
