"""Settling clocks: an estimate is valid only once its own observer has re-converged.

The facade (:mod:`estimator.facade`) flags ``valid.<output>`` False where an input of its
dependencies is stale, the output is not finite, or within ``config.warmup`` s of a start or a
reset.  On top of that each output has a clock per vehicle, ``progress``: the number of its
error time constants elapsed since the last event,
    progress = 0                      at a start, a reset, a step where an input it depends on
                                      is stale, or where its observability condition fails;
    progress += rate dt               otherwise (rate: its error's decay rate now, 1/s; 0 holds),
and the output is valid only while progress >= N_TAU = ln(50): the error it had at the event
has decayed to 2 % (the usual settling time, about 3.9 time constants).  An input back from a
dropout thus leaves the estimates invalid until they have caught up with it, each at its own
rate.  The rates and conditions are the mode's: ``fused`` by the rules of
:mod:`estimator.observers.convergence` (from its gains and state); every other mode settles
in ``config.warmup`` s after each event (rate N_TAU / warmup), with no observability rule.
Allocated once; :meth:`Settling.step` allocates nothing.
"""

from __future__ import annotations

import math

import numpy as np

from estimator.jit import bind, bind_leading, kernel

N_TAU = math.log(50.0)
"""Time constants to settle: 2 % of the error at the event left."""


@kernel
def advance(progress, rate, observable, set_stale, out_set, dt, valid, any_stale):
    """The clocks of the module doc over (outputs, n); valid &= progress >= N_TAU.
    ``set_stale`` (sets, n): a stale input in dependency set s; ``out_set`` (outputs,): the set
    of each output; ``any_stale``: False skips set_stale (every input fresh)."""
    for j in range(progress.shape[0]):
        s = out_set[j]
        for k in range(progress.shape[1]):
            if (any_stale and set_stale[s, k]) or not observable[j, k]:
                progress[j, k] = 0.0
            else:
                progress[j, k] = min(progress[j, k] + rate[j, k] * dt, N_TAU)
            if progress[j, k] < N_TAU:
                valid[j, k] = False


class FixedRate:
    """The rule of a mode without its own: every output settles in ``settle`` s."""

    def __init__(self, rate: np.ndarray, observable: np.ndarray, settle: float) -> None:
        rate.fill(N_TAU / settle if settle > 0 else math.inf)
        observable.fill(True)

    calls = ()
    """The bound calls of :meth:`step` (none)."""

    def reset(self, mask: np.ndarray | None = None) -> None:
        pass

    def step(self) -> None:
        pass


class Settling:
    """The clocks of ``n_out`` outputs for n vehicles.  ``rule(rate, observable)`` builds the
    mode's rule (an object with ``step()`` and ``reset(mask)``) over the two arrays.  The clocks
    read the facade's ``set_stale`` (sets, n) and clear its ``valid`` (outputs, n): arrays that
    stay the same objects (the step is bound to them, estimator.jit.bind_leading)."""

    def __init__(self, n_out: int, n: int, dt: float, out_set: np.ndarray, rule,
                 set_stale: np.ndarray, valid: np.ndarray) -> None:
        self.dt = dt
        self.progress = np.zeros((n_out, n))
        """Time constants elapsed per output (rows in output order) and vehicle."""
        self.rate = np.zeros((n_out, n))
        """1/s, the decay rate of each output's error at this step."""
        self.observable = np.ones((n_out, n), dtype=bool)
        self._out_set = np.asarray(out_set, dtype=np.intp)
        self.rule = rule(self.rate, self.observable)
        fixed = (self.progress, self.rate, self.observable, set_stale, self._out_set, dt, valid)
        self._advance = bind_leading(advance, fixed, (False,))
        self._advance_fresh = bind(advance, *fixed, False)

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Clocks back to 0, for every vehicle or where ``mask`` (n,) is True."""
        if mask is None:
            self.progress.fill(0.0)
        else:
            self.progress[:, mask] = 0.0
        self.rule.reset(mask)

    def step(self, any_stale: bool) -> None:
        """After the variant's step: the rates, then the clocks; ``valid`` is cleared where an
        output has not settled."""
        self.rule.step()
        self._advance(any_stale)

    def fresh_calls(self) -> tuple:
        """:meth:`step` with every input fresh as bound calls (the facade's compiled step)."""
        return tuple(self.rule.calls) + (self._advance_fresh,)


def rule_for(mode: str, variant, warmup: float):
    """The rule builder of :class:`Settling` for ``mode``."""
    if mode == "fused":
        from estimator.observers.convergence import Convergence
        return lambda rate, observable: Convergence(variant, rate, observable)
    return lambda rate, observable: FixedRate(rate, observable, warmup)
