"""Runs of a declared uncertainty as arrays: the cores' packed parameters and initial states.

A certificate, a falsifier or a risk estimate flies thousands of draws of one scenario that differ
in a few numbers. Building a Scenario per draw (each changed table rebuilt and checked, then its
plan packed) costs about 0.3 ms, a fifth of a run on the lane core. A Packing writes the drawn
values straight into the arrays the cores take instead: the closed-loop parameter vector
(simulation.closed_loop_params), the driver's configuration (a dispersed max_pitch) and the
nominal initial state. Where each dispersion goes is found once, by packing the scenario with
that dispersion alone at probe values, and a dispersion is packed only if writing its value (or
nominal x factor, for a relative one) into those entries gives, at every probe, bitwise the arrays
its Scenario gives. Otherwise, for the truth plant (whose parameters are not all plain values)
and in the air (whose rows each run draws from its own seed, and whose mean wind, turbulence and
gusts are not in the parameter vector at all), the runs go through a Scenario each, as before:
same numbers, slower.

Validity. A Scenario checks every drawn value; a packed run does not build one, so it relies on
uncertainty.check_reach, which built each dispersion alone at the ends of its reach. Every check
on a table a packed run can disperse bounds one value (or, for a relative factor, is monotone in
it), so each draw inside every dispersion's reach is valid. The one check of two values together,
a sine's amplitude times its frequency cubed, is why a sine with both dispersed is not packed. A
draw outside the reach (a normal's tail beyond NORMAL_REACH standard deviations) is checked by
building its Scenario, which raises the error the Scenario path would.

A run that is reported (a failure, a counterexample) gets its Scenario: Uncertainty.scenario_for.
"""

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from aerialmanip_cg.core import cached_pack
from aerialmanip_cg.runs import PackedRuns, Runs, stacked_air
from aerialmanip_cg.scenario import Gains, Scenario
from aerialmanip_cg.simulation import initial_state, plan
from aerialmanip_cg.uncertainty import (
    Dispersion,
    Uncertainty,
    UncertaintyError,
    apply,
    nominal_values,
    value_matrix,
    values_at,
    with_noise_seed,
)

# Where a dispersion's value goes: params entries, configuration keys, nominal initial-state entries.
_TARGETS = ("params", "config", "nominal")


def _arrays(s: Scenario) -> dict[str, np.ndarray]:
    """The three arrays a run of s is made of, the configuration's numbers by key order."""
    p = plan(s)
    return {
        "params": p.params,
        "config": np.array([float(p.config[k]) for k in sorted(p.config)]),
        "nominal": s.initial.nominal,
    }


def _probes(d: Dispersion, nominal: float) -> list[float]:
    """Values of d to find its entries with: its reach and its middle, each unlike the nominal."""
    reach = d.distribution.reach()
    probes = [*reach, 0.5 * (min(reach) + max(reach))]
    return list(dict.fromkeys(v for v in probes if v != nominal))


@dataclass(frozen=True)
class _Slot:
    """The entries of each array one dispersion writes; relative: the value multiplies the base's."""

    entries: dict[str, np.ndarray]
    relative: bool


class Packing:
    """How each dispersion of an uncertainty enters the runs' arrays (module docstring); `packed`
    is False when the runs need a Scenario each."""

    def __init__(self, u: Uncertainty):
        self.u = u
        self.base_plan = plan(u.scenario)
        self.base = _arrays(u.scenario)
        self.config_keys = tuple(sorted(self.base_plan.config))
        self.slots = None if u.scenario.truth_plant else self._slots()
        # The configuration keys a dispersion changes (a limit's, never a step count): only these
        # are rewritten per run, so the others keep their type.
        changed = {int(k) for slot in self.slots or () for k in slot.entries["config"]}
        self.changed_config = tuple(self.config_keys[k] for k in sorted(changed))
        low, high = zip(*(_bounds(d) for d in u.dispersions), strict=True) if u.dispersions else ((), ())
        self.low, self.high = np.array(low, dtype=float), np.array(high, dtype=float)

    @property
    def packed(self) -> bool:
        return self.slots is not None

    def _slots(self) -> list[_Slot] | None:
        if self.u.scenario.wind.air:
            return None
        u, nominal = self.u, nominal_values(self.u.scenario, self.u.dispersions)
        sines = [(d.index, d.sub) for d in u.dispersions if d.key == "sines"]
        slots = []
        for d in u.dispersions:
            if d.key == "sines" and {(d.index, "amplitude"), (d.index, "frequency")} <= set(sines):
                return None
            probes = _probes(d, nominal[d.name])
            try:
                seen = [_arrays(apply(u.scenario, (d,), {**nominal, d.name: v}, "a probe")) for v in probes]
            except UncertaintyError:  # a middle probe a choice cannot draw: left to the Scenarios
                return None
            changed = {t: [_bits(s[t]) != _bits(self.base[t]) for s in seen] for t in _TARGETS}
            entries = {t: np.flatnonzero(np.any(changed[t], axis=0)) for t in _TARGETS}
            slot = _Slot(entries, d.relative)
            if any(not _same(self._write(slot, {}, np.array([v])), s) for v, s in zip(probes, seen, strict=True)):
                return None
            slots.append(slot)
        return slots

    def _write(self, slot: _Slot, arrays: dict, values: np.ndarray) -> dict[str, np.ndarray]:
        """arrays (the base's, one row per value, when empty) with slot's entries set to values."""
        if not arrays:
            arrays = {t: np.repeat(self.base[t][None], values.size, axis=0) for t in _TARGETS}
        for t, where in slot.entries.items():
            if where.size:
                column = values[:, None]
                arrays[t][:, where] = self.base[t][where] * column if slot.relative else column
        return arrays

    def runs(self, values: np.ndarray, offsets: np.ndarray, axes: np.ndarray | None = None) -> PackedRuns:
        """The packed runs of drawn values (n, d) with initial states nominal + offsets (n, 18),
        the offsets added on `axes` only when given. Rows outside the reach are checked by their
        Scenario (module docstring)."""
        n = values.shape[0]
        outside = np.flatnonzero(np.any((values < self.low) | (values > self.high), axis=1)) if values.size else []
        for k in outside:
            self.u.scenario_for(dict(zip(self.u.parameters, map(float, values[k]), strict=True)))
        arrays = {t: np.repeat(self.base[t][None], n, axis=0) for t in _TARGETS}
        for j, slot in enumerate(self.slots):
            arrays = self._write(slot, arrays, values[:, j])
        configs, group = np.unique(arrays["config"], axis=0, return_inverse=True)
        p = self.base_plan
        column = {key: self.config_keys.index(key) for key in self.changed_config}
        config = tuple({**p.config, **{key: float(c[k]) for key, k in column.items()}} for c in configs)
        x0 = arrays["nominal"]
        if axes is None:
            x0 = x0 + offsets
        else:
            x0[:, axes] += offsets[:, axes]
        states = np.zeros((n, p.n_state))
        states[:, : x0.shape[1]] = x0  # the controller's states start at zero (initial_state)
        return PackedRuns(p, config, np.asarray(group).reshape(n), np.ascontiguousarray(arrays["params"]), states)


def _bits(a: np.ndarray) -> np.ndarray:
    """a's float64 entries as integers: equal iff bitwise equal (0.0 and -0.0 differ)."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.int64)


def _same(a: dict, b: dict) -> bool:
    return all(np.array_equal(_bits(a[t][0]), _bits(b[t])) for t in _TARGETS)


def _bounds(d: Dispersion) -> tuple[float, float]:
    reach = d.distribution.reach()
    return min(reach), max(reach)


def draws(u: Uncertainty, seed: int, runs: range, packing: Packing | None = None) -> Runs:
    """Runs `runs` of the random draws with `seed` (Uncertainty.draw's numbers): packed when the
    uncertainty packs, else a (scenario, initial state) pair each."""
    packing = packing or Packing(u)
    if not packing.packed:
        return [u.draw(seed, k)[:2] for k in runs]
    unit, offsets = u.random_numbers(seed, runs)
    return packing.runs(value_matrix(u.dispersions, unit), offsets)


def pack_runs(runs: Sequence[tuple[Scenario, np.ndarray]]) -> PackedRuns | None:
    """(scenario, initial state) runs as PackedRuns, each planned once, for a caller that flies
    them again and again (tune's design draws, a candidate's gains each time: with_gains); None
    when they do not share one step function and state size, or have rotors (whose initial
    thrusts are the mixer's commands for the gains' control, simulation.initial_state)."""
    if any(s.rotors is not None for s, _ in runs):
        return None
    plans = [plan(s) for s, _ in runs]
    if not plans or len({(p.step, p.n_state) for p in plans}) != 1:
        return None
    keys = [tuple(sorted(p.config.items())) for p in plans]
    configs = list(dict.fromkeys(keys))
    group = np.array([configs.index(k) for k in keys])
    x0 = np.array([initial_state(s, x) for s, x in runs], dtype=np.float64)
    params = np.array([p.params for p in plans])
    if any(p.wind is not None for p in plans) and len(configs) != 1:  # the air's rows stack for one run length
        return None
    return PackedRuns(plans[0], tuple(dict(c) for c in configs), group, params, x0, stacked_air(plans))


def with_gains(runs: PackedRuns, gains: Gains) -> PackedRuns:
    """runs with their controller's gains replaced: the closed-loop parameter vector's last block
    (simulation.closed_loop_params), as a Scenario with these gains packs it."""
    packed = cached_pack(gains, "gains")
    params = runs.params.copy()
    params[:, params.shape[1] - packed.size :] = packed
    return replace(runs, params=params)


class UnitCube:
    """The search space of the falsifier and of a risk estimate: points of the unit cube, one
    axis per dispersion (through its inverse CDF) and per initial-state component with a spread
    (nominal + (2 u - 1) spread), -> runs of the uncertainty: packed, and a Scenario for a run
    that is reported. A uniform point is a draw of the declared uncertainty."""

    def __init__(self, u: Uncertainty, seed: int):
        self.u, self.seed = u, seed
        self.axes = u.initial_axes
        self.d = len(u.dispersions)
        self.dim = self.d + self.axes.size
        self.packing = Packing(u)

    def runs(self, points: np.ndarray, first: int) -> Runs:
        """The runs of points (n, dim), numbered from first (each run's noise seed)."""
        if not self.packing.packed:
            return [self.run(z, first + i)[:2] for i, z in enumerate(points)]
        offsets = np.zeros((points.shape[0], self.u.scenario.initial.spread.size))
        offsets[:, self.axes] = (2.0 * points[:, self.d :] - 1.0) * self.u.scenario.initial.spread[self.axes]
        return self.packing.runs(value_matrix(self.u.dispersions, points[:, : self.d]), offsets, self.axes)

    def run(self, z: np.ndarray, k: int) -> tuple[Scenario, np.ndarray, dict[str, float]]:
        values = values_at(self.u.dispersions, z[None, : self.d])[0] if self.d else {}
        scenario = with_noise_seed(self.u.scenario_for(values), self.seed, k)
        initial = scenario.initial  # the drawn one: an initial.nominal dispersion moves its centre
        x0 = initial.nominal.copy()
        x0[self.axes] += (2.0 * z[self.d :] - 1.0) * initial.spread[self.axes]
        return scenario, x0, values
