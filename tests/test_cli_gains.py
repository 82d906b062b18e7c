"""``estimator gains``: the derived gains of a service config's vehicle with their rules and
margins, at the config's rate or ``--rate``; overrides marked; bad input exits 2 (real CLI)."""

from __future__ import annotations

import subprocess
import sys


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "estimator", "gains", *args],
                          capture_output=True, text=True, timeout=300)


def test_gains_prints_rules_and_margins_at_the_rate_asked_for(config_dir):
    service = str(config_dir / "service.yaml")
    out = _cli("--config", service, "--mode", "paper")
    assert out.returncode == 0, out.stderr
    assert "mode paper  dt 0.01 s (100 Hz)" in out.stdout
    assert "paper.wheel_force.rho = 3000 rad/s^2  [rule]" in out.stdout
    assert "bound (l + rho/eta) dt < 2 (notes 8): 0.85 vs 2, margin 57 %" in out.stdout
    slow = _cli("--config", service, "--rate", "50")             # fused at 50 Hz
    assert slow.returncode == 0, slow.stderr
    assert "fused.base.velocity.l_r = 94 1/s  [rule]" in slow.stdout    # capped: 1.9/dt - 1


def test_an_override_is_marked_and_a_bad_one_exits_2(config_dir):
    observer = config_dir / "observer.yaml"
    text = observer.read_text()
    observer.write_text(text.replace("    l_r: auto ", "    l_r: 60.0 ", 1))
    service = str(config_dir / "service.yaml")
    out = _cli("--config", service, "--mode", "paper")
    assert "paper.velocity.l_r = 60 1/s  [override (the file's value)]" in out.stdout
    bad = _cli("--config", service, "--mode", "paper", "--rate", "20")
    assert bad.returncode == 2
    assert "observer.yaml: paper.velocity.l_r:" in bad.stderr and "unstable" in bad.stderr
