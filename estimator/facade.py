"""The estimator facade: input buffer -> sanitising -> variant (observers in order) -> outputs.

    est = Estimator(vehicle, load_observer_config(), n=1)
    est.inputs.ax[0] = 0.3          # write inputs in place (SI, see INPUTS)
    est.step()                      # one fixed step of config.dt
    est.outputs.vx[0], est.valid.vx[0], est.input_fresh.ax[0]

Every array is allocated here, once; a step allocates nothing.  Inputs, outputs and flags are
each one (width, n) array with named views (a per-vehicle signal is a contiguous row (n,), a
per-wheel one four rows seen as (n, 4)), so sanitising and validity are a few kernels over
whole blocks whatever the number of signals, compiled with the variant's step into one program
(estimator.step_program; only the flags of a step with something not finite are reduced in
numpy):
  * an input entry that is not finite (NaN, inf; the CAN edge writes NaN for stale or rejected
    data) is replaced for the observers by its last finite value, ``input_fresh.<name>`` is
    False for that vehicle (for per-wheel inputs: False if any wheel's value is bad) and
    ``stale_count`` counts the steps;
  * ``valid.<output>`` is True iff every input in :data:`DEPENDS` of that output was fresh at this
    step, the output is finite, ``config.warmup`` s have passed since a start or a reset, and
    the output's own observer has settled since the last of these events
    (:mod:`estimator.validity`: settling clocks at the rates of the mode's rule, restarted where
    its observability condition fails).  The state keeps running on held inputs and recovers
    when fresh inputs return (docs/estimator.md has the table and the recovery figures);
  * if an output ever becomes non-finite (an absurd but finite input overflowing a state), the
    variant restarts those vehicles (its optional ``reset_vehicles(mask)``, else ``reset()``)
    and ``resets`` is incremented, so the loop never stays poisoned.
"""

from __future__ import annotations

import math

import numpy as np

from estimator import signals
from estimator.jit import bind, kernel
from estimator.observer_config import ObserverConfig
from estimator.signals import layout
from estimator.step_program import compile_program
from estimator.validity import Settling, rule_for
from estimator.variants import variant_module
from estimator.vehicle_config import VehicleParams

INPUTS: tuple[tuple[str, int], ...] = layout(signals.INPUTS)
"""Input name and width (1: shape (n,), 4: shape (n, 4) in wheel order), in block order
(units and meaning: :data:`estimator.signals.INPUTS`)."""

OUTPUTS: tuple[tuple[str, int], ...] = layout(signals.OUTPUTS)
"""Output name and width, in block order (:data:`estimator.signals.OUTPUTS`)."""

DEPENDS: dict[str, tuple[str, ...]] = signals.DEPENDS
"""Which inputs each output depends on (:data:`estimator.signals.OUTPUTS`)."""


@kernel
def _finite_flags(rows, finite) -> bool:
    """finite = isfinite(rows), both (k, n); True if every value is finite."""
    ok = True
    for j in range(rows.shape[0]):
        for k in range(rows.shape[1]):
            f = math.isfinite(rows[j, k])
            finite[j, k] = f
            ok = ok and f
    return ok


@kernel
def _take_inputs(raw, finite, clean, fresh, stale, stale_count, starts, widths, ok) -> None:
    """The inputs of :meth:`Estimator.step` taken: ``finite`` = isfinite(raw) (rows, n);
    ``ok[0]`` True if every one is finite.  Then clean = raw and every input fresh; else clean
    = raw where finite (the last finite value held elsewhere), input j (rows ``starts[j]`` to
    ``starts[j] + widths[j]``) fresh where all its rows are finite, ``stale`` = not fresh
    (inputs, n) and ``stale_count`` += 1 where stale."""
    all_finite = _finite_flags(raw, finite)
    ok[0] = all_finite
    for j in range(raw.shape[0]):
        for k in range(raw.shape[1]):
            if all_finite or finite[j, k]:
                clean[j, k] = raw[j, k]
    for j in range(fresh.shape[0]):
        for k in range(fresh.shape[1]):
            f = True
            if not all_finite:
                for r in range(starts[j], starts[j] + widths[j]):
                    f = f and finite[r, k]
                stale[j, k] = not f
                if not f:
                    stale_count[j, k] += 1
            fresh[j, k] = f


@kernel
def _age_and_check(age, warmup_steps, warm, out_rows, finite_out, valid, ok) -> bool:
    """After the variant's step: age += 1, warm = age > warmup_steps, finite_out =
    isfinite(outputs), ``ok[1]`` True if every output is finite; if so and the inputs were
    (``ok[0]``, :func:`_take_inputs`), valid = warm (every output of a vehicle).  Returns
    ``ok[0] and ok[1]``: False leaves the flags to :meth:`Estimator._after_variant`."""
    for k in range(age.shape[0]):
        age[k] += 1
        warm[k] = age[k] > warmup_steps
    ok[1] = _finite_flags(out_rows, finite_out)
    if ok[0] and ok[1]:
        for j in range(valid.shape[0]):
            for k in range(valid.shape[1]):
                valid[j, k] = warm[k]
    return ok[0] and ok[1]


@kernel
def _mask_available(valid, available) -> None:
    """valid &= available: ``valid`` (outputs, n), ``available`` (outputs, 1) False for an
    output whose inputs the car does not have."""
    for j in range(valid.shape[0]):
        for k in range(valid.shape[1]):
            valid[j, k] = valid[j, k] and available[j, 0]


class Buffer:
    """Named views into one preallocated array.  Storage ``rows`` is (width, n): a width-1
    signal is the row ``rows[c]`` (n,), a width-4 one ``rows[c:c+4].T`` (n, 4); ``block`` is
    the same storage seen as (n, width) (vehicle i's signals are ``block[i]``, columns from
    ``starts``).  Attributes cannot be rebound: write in place (``buf.ax[0] = 1.0``)."""

    def __init__(self, n: int, layout: tuple[tuple[str, int], ...], dtype=float,
                 fill=0) -> None:
        width = sum(k for _, k in layout)
        rows = np.full((width, n), fill, dtype=dtype)
        starts, col = [], 0
        object.__setattr__(self, "rows", rows)
        object.__setattr__(self, "block", rows.T)
        object.__setattr__(self, "names", tuple(name for name, _ in layout))
        for name, k in layout:
            starts.append(col)
            view = rows[col] if k == 1 else rows[col:col + k].T
            object.__setattr__(self, name, view)
            col += k
        object.__setattr__(self, "starts", np.array(starts, dtype=np.intp))

    def __setattr__(self, name, value):
        raise AttributeError(f"{name}: write in place, e.g. buffer.{name}[...] = value")


class Estimator:
    """One estimator for a batch of n vehicles running ``config.mode`` at ``config.dt``.

    ``absent``: inputs the car does not have (not in its CAN mapping; the CAN edge writes 0).
    The outputs that need one (:func:`estimator.signals.available`) are flagged invalid at
    every step; ``available`` says which outputs are left."""

    def __init__(self, vehicle: VehicleParams, config: ObserverConfig, n: int = 1,
                 absent: tuple[str, ...] = ()) -> None:
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        unknown = set(absent) - {name for name, _ in INPUTS}
        if unknown:
            raise ValueError(f"absent: unknown inputs {sorted(unknown)}")
        self.vehicle, self.config, self.n, self.dt = vehicle, config, n, config.dt
        module = variant_module(config.mode)
        depends = getattr(module, "DEPENDS", DEPENDS)
        self.inputs = Buffer(n, INPUTS)
        self._clean = Buffer(n, INPUTS)
        self.outputs = Buffer(n, OUTPUTS)
        out_names = tuple(name for name, _ in OUTPUTS)
        in_names = tuple(name for name, _ in INPUTS)
        self.valid = Buffer(n, tuple((name, 1) for name in out_names), dtype=bool, fill=False)
        self.input_fresh = Buffer(n, tuple((name, 1) for name in in_names), dtype=bool,
                                  fill=False)
        self._stale_count = np.zeros((len(in_names), n), dtype=np.int64)
        self.stale_count = self._stale_count.T
        """(n, len(INPUTS)): steps at which each input (INPUTS order) was not finite."""
        self.resets = 0
        """Times the variant was reset because an output became non-finite."""
        self._finite_in = np.zeros(self.inputs.rows.shape, dtype=bool)
        self._stale = np.zeros((len(in_names), n), dtype=bool)
        self._finite_out = np.zeros(self.outputs.rows.shape, dtype=bool)
        self._input_widths = np.array([k for _, k in INPUTS], dtype=np.intp)
        self._ok = np.zeros(2, dtype=bool)
        """[every input finite, every output finite] at the last step (the take, the check)."""
        # one 'any dependency stale' row per distinct dependency set, and per output:
        # (finite rows of the output, its set's row, its valid row)
        sets: dict[tuple[str, ...], int] = {}
        for out in out_names:
            sets.setdefault(tuple(sorted(depends[out])), len(sets))
        self._set_masks = np.zeros((len(sets), len(in_names), 1), dtype=bool)
        for names, k in sets.items():
            for name in names:
                self._set_masks[k, in_names.index(name), 0] = True
        self._set_stale = np.zeros((len(sets), n), dtype=bool)
        self._out_fin = np.zeros((len(out_names), n), dtype=bool)
        self._valid_of = []
        out_set = [sets[tuple(sorted(depends[name]))] for name in out_names]
        for j, (c, (_, k)) in enumerate(zip(self.outputs.starts, OUTPUTS, strict=True)):
            set_row = self._set_stale[out_set[j]]
            self._valid_of.append((self._finite_out[c:c + k], self._out_fin[j], k, set_row,
                                   self.valid.rows[j]))
        self._variant = module.Variant(vehicle, config.mode_gains, n, config.dt, self._clean,
                                       self.outputs)
        self.available = signals.available({name for name, _ in INPUTS} - set(absent),
                                           config.mode, depends)
        """Output name -> False where an input it depends on is absent (never valid)."""
        self._available = np.array([[self.available[out]] for out in out_names], dtype=bool)
        # The variant may read which inputs were fresh at this step (slow adaptive states
        # should not learn from held values); the protocol does not require it to.
        self._variant.input_fresh = self.input_fresh
        self.settling = Settling(len(out_names), n, config.dt, np.array(out_set),
                                 rule_for(config.mode, self._variant, config.warmup),
                                 self._set_stale, self.valid.rows)
        """The settling clocks of the validity flags (:mod:`estimator.validity`)."""
        # Warm-up: outputs are invalid for config.warmup s after a start or a reset, while the
        # observers converge from their initial state (a restart mid-drive starts roll at 0).
        self.warmup_steps = int(round(config.warmup / config.dt))
        self._age = np.zeros(n, dtype=np.int64)
        self._warm = np.zeros(n, dtype=bool)
        # The facade's kernels bound once to their arrays (estimator.jit.bind: the
        # dispatcher would type every argument at each call)
        self._take = bind(_take_inputs, self.inputs.rows, self._finite_in, self._clean.rows,
                          self.input_fresh.rows, self._stale, self._stale_count,
                          self.inputs.starts, self._input_widths, self._ok)
        self._check = bind(_age_and_check, self._age, self.warmup_steps, self._warm,
                           self.outputs.rows, self._finite_out, self.valid.rows, self._ok)
        self._mask = bind(_mask_available, self.valid.rows, self._available)
        self._program = None
        """A primed step as one compiled call (:meth:`step`, :meth:`_compile`)."""
        # Compile now what the variant's step calls (estimator.jit compiles a kernel at its first
        # call: seconds on a cold cache), so that the first real step is on time and a daemon
        # says READY=1 only when it is: one step on the zeroed buffers, then the initial state.
        self.step()
        self._program = self._compile()           # compiled here too, for its first step
        self.reset()
        self.outputs.rows.fill(0.0)
        self._finite_in.fill(False)
        self._finite_out.fill(False)
        self._warm.fill(False)
        self.resets = 0

    @property
    def variant(self):
        """The running variant (its observers are attributes, for inspection and tests)."""
        return self._variant

    def reset(self) -> None:
        """Restart every observer; held inputs, flags and counters are cleared."""
        self._variant.reset()
        self._clean.rows.fill(0.0)
        self.valid.rows.fill(False)
        self.input_fresh.rows.fill(False)
        self._stale_count.fill(0)
        self._age.fill(0)
        self.settling.reset()

    def _compile(self):
        """A primed step (inputs taken, the variant's primed calls, the check, the settling
        clocks, the availability mask) as one program (estimator.step_program.compile_program),
        or None where the variant's step is not bound calls or they cannot be compiled.  The
        program stops after the check where an input or an output was not finite (it returns
        the check's position): :meth:`_after_variant` finishes that step in Python."""
        primed_calls = getattr(self._variant, "primed_calls", None)
        calls = primed_calls() if primed_calls is not None else None
        if calls is None:
            return None
        return compile_program((self._take,) + tuple(calls) + (self._check,)
                               + self.settling.fresh_calls() + (self._mask,),
                               guards=frozenset({1 + len(calls)}),
                               cycles=(self.inputs.rows, self.outputs.rows, self.valid.rows))

    def step(self) -> None:
        """Sanitise the inputs, run one step of the variant, set the validity flags.

        One compiled call where the variant allows (:meth:`_compile`), else the same kernels
        called one by one.  Only when something is not finite are the per-output reductions
        of the flags done, in Python (:meth:`_after_variant`)."""
        if self.primed:
            self.finish_stopped(self._program())
            return
        self._take()
        self._variant.step()
        if not self._check():
            self._after_variant()
            return
        self.settling.step(False)
        self._mask()

    @property
    def compiled(self) -> bool:
        """True when this estimator's steps run as one compiled program once primed."""
        return self._program is not None

    @property
    def primed(self) -> bool:
        """True when :meth:`step` runs its compiled program (there is one and the variant has
        made its first step): :meth:`run_cycles` may then be used."""
        return self._program is not None and self._variant.primed

    def run_cycles(self, rows, stamps, first: int, last: int, t_out, values_out, flags_out,
                   progress) -> bool:
        """:meth:`step` over the cycles ``first`` to ``last`` of a replay, inputs from ``rows``
        (cycles, inputs, n = 1), the outputs and flags of each into a row of the chunk
        ``t_out``, ``values_out``, ``flags_out`` (estimator.step_program.CyclesCall says what
        ``progress`` holds).  Only when :attr:`primed`.  Where it stopped at a guard,
        :meth:`finish_stopped` ends that cycle's step.  False if nothing could run (an AOT
        build without this loop)."""
        return self._program.cycles(rows, stamps, first, last, t_out, values_out, flags_out,
                                    progress)

    def finish_stopped(self, stopped: int) -> None:
        """End the step that the compiled program (or :meth:`run_cycles`) stopped at its check
        (``stopped`` >= 0; -1: it did not stop)."""
        if stopped >= 0:
            self._after_variant()

    def _after_variant(self) -> None:
        """:meth:`step` after a check that found an input or an output not finite: the flags,
        the settling clocks, a restart of poisoned vehicles."""
        inputs_ok, outputs_ok = bool(self._ok[0]), bool(self._ok[1])
        self._flag_bad(inputs_ok)
        self.settling.step(not inputs_ok)
        self._mask()
        if not outputs_ok:
            self._restart_poisoned()

    def _flag_bad(self, inputs_ok: bool) -> None:
        """valid where an input was stale or an output not finite (the per-output reductions)."""
        if inputs_ok:
            self._set_stale.fill(False)
        else:
            for k in range(len(self._set_masks)):
                np.logical_or.reduce(self._stale, axis=0, where=self._set_masks[k],
                                     initial=False, out=self._set_stale[k])
        for rows, out_fin, k, set_row, valid in self._valid_of:
            if k == 1:
                np.greater(rows[0], set_row, out=valid)            # finite and not stale
            else:
                np.logical_and.reduce(rows, axis=0, out=out_fin)
                np.greater(out_fin, set_row, out=valid)
        np.logical_and(self.valid.rows, self._warm, out=self.valid.rows)

    def _restart_poisoned(self) -> None:
        """Restart the vehicles with a non-finite output (rare path: may allocate)."""
        bad = ~self._finite_out.all(axis=0)
        per_vehicle = getattr(self._variant, "reset_vehicles", None)
        if per_vehicle is not None:
            per_vehicle(bad)
            self._age[bad] = 0
            self.settling.reset(bad)
        else:
            self._variant.reset()
            self._age.fill(0)
            self.settling.reset()
        self.resets += 1


def compile_all() -> None:
    """Compile (or load from the cache) the kernels of every variant, with the shipped vehicle
    and observer files: a cache prepared ahead of a start (tests/hil/run does it for the VM)."""
    from estimator.observer_config import load_observer_config
    from estimator.variants import VARIANTS
    from estimator.vehicle_config import load_vehicle

    vehicle = load_vehicle()
    for mode in VARIANTS:
        Estimator(vehicle, load_observer_config(vehicle=vehicle, mode=mode), n=1)
