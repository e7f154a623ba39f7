# The fixed part of every module `pbrsc compile --emit python` writes: array
# operations for NumPy and PyTorch, and the Reward class. The generated part
# (tables and the straight-line `_values` / `_reset_values`) follows it.
#
# Values are 2-D arrays [n_envs, width] (scalars [n_envs, 1]) or Python
# floats (constants). Every operation means what it means in pbrsc's
# evaluator: `min`/`max` ignore a NaN operand (IEEE minNum), comparisons and
# logic give 1.0 or 0.0, `select` picks where its condition is non-zero,
# `exp`... are the backend's, `erf` and `wrap` the evaluator's formulas.

import math as _math


class _Ops:
    """The array namespace of one call: NumPy or PyTorch, one dtype and device."""

    def __init__(self, like, n):
        self.n = n
        self.torch = type(like).__module__.split(".")[0] == "torch"
        if self.torch:
            import torch

            self.xp = torch
            self.dtype = like.dtype if like.is_floating_point() else torch.get_default_dtype()
            self.device = like.device
        else:
            import numpy

            self.xp = numpy
            like = numpy.asarray(like)
            self.dtype = like.dtype if numpy.issubdtype(like.dtype, numpy.floating) else numpy.float64
            self.device = None

    # Conversions.
    def array(self, x):
        if self.torch:
            return self.xp.as_tensor(x, dtype=self.dtype, device=self.device)
        return self.xp.asarray(x, dtype=self.dtype)

    def copy(self, x):
        return x.clone() if self.torch else x.copy()

    def const(self, values):
        return self.array([list(values)])

    def zeros(self, *shape):
        if self.torch:
            return self.xp.zeros(shape, dtype=self.dtype, device=self.device)
        return self.xp.zeros(shape, dtype=self.dtype)

    def wide(self, x, width):
        """`x` as an [n, width] array (a constant or a scalar column spread)."""
        if isinstance(x, float):
            return self.zeros(self.n, width) + x
        if tuple(x.shape) == (self.n, width):
            return x
        return self.zeros(self.n, width) + x

    def column(self, x):
        """A scalar value as an [n] array."""
        return self.wide(x, 1)[:, 0]

    def flag(self, b):
        if isinstance(b, bool):
            return 1.0 if b else 0.0
        if self.torch:
            return b.to(self.dtype)
        return b.astype(self.dtype)

    def tensor(self, x):
        return self.array(x) if isinstance(x, float) else x

    def cat(self, parts):
        wide = [self.wide(p, 1) if isinstance(p, float) else p for p in parts]
        wide = [self.wide(p, p.shape[1]) for p in wide]
        if self.torch:
            return self.xp.cat(wide, dim=1)
        return self.xp.concatenate(wide, axis=1)

    def quiet(self):
        """NumPy's warnings off (a division by zero is inf, as in the evaluator)."""
        if self.torch:
            import contextlib

            return contextlib.nullcontext()
        return self.xp.errstate(all="ignore")

    def ids(self, env_ids):
        if env_ids is None:
            return slice(None)
        if self.torch:
            ids = self.xp.as_tensor(env_ids, device=self.device)
            return ids.nonzero().flatten() if ids.dtype == self.xp.bool else ids.long()
        ids = self.xp.asarray(env_ids)
        return ids.nonzero()[0] if ids.dtype == bool else ids.astype(self.xp.int64)

    # Elementwise operations.
    def exp(self, x):
        return self.xp.exp(x)

    def log(self, x):
        return self.xp.log(x)

    def sqrt(self, x):
        return self.xp.sqrt(x)

    def abs(self, x):
        return self.xp.abs(x)

    def sign(self, x):
        return self.xp.sign(x)

    def sin(self, x):
        return self.xp.sin(x)

    def cos(self, x):
        return self.xp.cos(x)

    def tan(self, x):
        return self.xp.tan(x)

    def asin(self, x):
        return self.xp.asin(x) if self.torch else self.xp.arcsin(x)

    def acos(self, x):
        return self.xp.acos(x) if self.torch else self.xp.arccos(x)

    def tanh(self, x):
        return self.xp.tanh(x)

    def floor(self, x):
        return self.xp.floor(x)

    def where(self, c, a, b):
        # Constants as arrays of the dtype: NumPy would make two floats float64.
        return self.xp.where(c != 0, self.tensor(a), self.tensor(b))

    def fmin(self, a, b):
        return self.xp.fmin(self.tensor(a), self.tensor(b))

    def fmax(self, a, b):
        return self.xp.fmax(self.tensor(a), self.tensor(b))

    def pow(self, a, b):
        if self.torch:
            return self.xp.pow(self.tensor(a), b) if not isinstance(b, float) else self.xp.pow(a, b)
        return self.xp.power(a, b)

    def mod(self, a, b):
        """The floored remainder (the sign of b), as pbrsc computes it."""
        if self.torch:
            return self.xp.remainder(self.tensor(a), self.tensor(b))
        return self.xp.remainder(a, b)

    def atan2(self, y, x):
        if self.torch:
            return self.xp.atan2(self.tensor(y), self.tensor(x))
        return self.xp.arctan2(y, x)

    def and_(self, a, b):
        return self.flag((self.tensor(a) != 0) & (self.tensor(b) != 0))

    def or_(self, a, b):
        return self.flag((self.tensor(a) != 0) | (self.tensor(b) != 0))

    def wrap(self, x):
        # The evaluator's formula: whole turns off, then (-pi, pi].
        turned = x - _math.tau * self.floor((x + _math.pi) / _math.tau)
        return self.where(self.flag(turned <= -_math.pi), turned + _math.tau, turned)

    def erf(self, x):
        # The evaluator's formula: Taylor series to x^15 below 0.8,
        # Abramowitz and Stegun 7.1.26 above; the sign of x restored.
        a = self.abs(x)
        a2 = a * a
        series = (2.0 / _math.sqrt(_math.pi)) * a * (
            1.0 + a2 * (-1.0 / 3.0 + a2 * (1.0 / 10.0 + a2 * (-1.0 / 42.0 + a2 * (
                1.0 / 216.0 + a2 * (-1.0 / 1320.0 + a2 * (1.0 / 9360.0 - a2 / 75600.0)))))))
        t = 1.0 / (1.0 + 0.3275911 * a)
        poly = t * (0.254829592 + t * (-0.284496736 + t * (
            1.421413741 + t * (-1.453152027 + t * 1.061405429))))
        tail = 1.0 - poly * self.exp(-a2)
        y = self.where(self.flag(a < 0.8), series, tail)
        return self.where(self.flag(x != x), x, self.where(self.flag(x < 0), -y, y))

    # Reductions over the components, in order, as the evaluator folds them.
    def _fold(self, x, f):
        acc = x[:, 0:1]
        for k in range(1, x.shape[1]):
            acc = f(acc, x[:, k:k + 1])
        return acc

    def sum(self, x):
        return self._fold(x, lambda a, b: a + b)

    def prod(self, x):
        return self._fold(x, lambda a, b: a * b)

    def min(self, x):
        return self._fold(x, self.fmin)

    def max(self, x):
        return self._fold(x, self.fmax)


class Reward:
    """The spec's reward for `n_envs` envs, with its per-env state (history of
    `prev`, states, previous potentials), on NumPy arrays or PyTorch tensors.

    Call `reset(None, signals)` (or `reset(ids, signals)` with ids naming every
    env, as legged_gym's and Isaac Lab's first `reset_idx` does) once before
    the first step (every env starts an episode), `step(signals)` after every env step with the signals after
    it (`done`, `failed`, `timeout` set where the episode ended), then
    `reset(env_ids, signals)` with the signals of the envs just reset.
    """

    def __init__(self, n_envs):
        self.n_envs = int(n_envs)
        self._history = None
        self._potentials = None
        self.set_progress(0, 0)

    def set_progress(self, iterations, env_steps):
        """Training progress (iterations and env steps done, all envs):
        terms with a `curriculum` take their weight at it, and scheduled
        constants their value, as pbrsc's trainer sets it before each
        iteration."""
        self.weights = tuple(
            w if c is None else w * _factor(c, iterations, env_steps)
            for w, c in zip(_WEIGHTS, _CURRICULA))
        self._factors = tuple(_factor(c, iterations, env_steps) for c in _CONSTANT_CURRICULA)

    def _signals(self, signals):
        missing = [name for name in SIGNALS if name not in signals]
        if missing:
            raise KeyError(
                "the reward reads the signals %s, which are missing (it reads: %s)"
                % (", ".join(missing), ", ".join(SIGNALS)))
        like = signals[next(iter(SIGNALS))] if SIGNALS else next(iter(signals.values()), 0.0)
        o = _Ops(like, self.n_envs)
        o.factors = self._factors
        out = {}
        for name, width in SIGNALS.items():
            x = o.array(signals[name])
            size = 1
            for d in tuple(x.shape)[1:]:
                size *= d
            if x.ndim == 0 or x.shape[0] != self.n_envs or size != width:
                raise ValueError(
                    "signal `%s` has shape %s; expected [%d] or [%d, %d]"
                    % (name, tuple(x.shape), self.n_envs, self.n_envs, width)
                    if width == 1 else
                    "signal `%s` has shape %s; expected [%d, %d] in the schema's component order"
                    % (name, tuple(x.shape), self.n_envs, width))
            out[name] = x.reshape(self.n_envs, width)
        return o, out

    def reset(self, env_ids, signals):
        """Starts new episodes for `env_ids` (indices or a boolean mask; None:
        every env) from `signals` (all envs; those of env_ids are read)."""
        o, s = self._signals(signals)
        ids = o.ids(env_ids)
        if self._history is None:
            if env_ids is not None and not self._every_env(o, ids):
                raise RuntimeError(
                    "the first reset must be of every env: reset(None, signals), or "
                    "reset(ids, signals) with ids naming all %d envs" % self.n_envs)
            self._history = [o.zeros(depth, self.n_envs, width) for width, depth in _SLOTS]
            self._potentials = [o.zeros(self.n_envs) for _ in _POTENTIALS]
        for ring in self._history:
            ring[:, ids] = 0.0
        with o.quiet():
            values = _reset_values(o, s)
        for p, value in enumerate(values):
            self._potentials[p][ids] = o.column(value)[ids]

    def _every_env(self, o, ids):
        """Whether the indices `ids` name every one of the envs."""
        covered = o.zeros(self.n_envs)
        covered[ids] = 1.0
        return bool((covered > 0).all())

    def step(self, signals):
        """The rewards of the step whose resulting signals are `signals`:
        (total [n_envs], {term: [n_envs]})."""
        if self._history is None:
            raise RuntimeError("reset(None, signals) must come before the first step")
        o, s = self._signals(signals)
        with o.quiet():
            return self._step(o, s)

    def _step(self, o, s):
        values, tracked = _values(o, s, self._history)
        dt = o.column(s[_DT]) if _DT is not None else None
        done = o.column(s[_DONE]) if _DONE is not None else None
        terms = {}
        total = o.zeros(self.n_envs)
        # Clipped terms first, then the clip, then the terms added after it.
        for clipped_pass in (True, False):
            for t, name in enumerate(TERMS):
                if (_CLIPPED[t] if _ONLY_POSITIVE else True) != clipped_pass:
                    continue
                value = o.column(values[t])
                weight = self.weights[t]
                p = _POTENTIAL_OF[t]
                if p is not None:
                    previous = self._potentials[p]
                    difference = weight * (_GAMMA_S * value - previous)
                    terms[name] = o.where(done, 0.0, difference)
                    # A copy: `value` may be a view of the caller's buffer.
                    self._potentials[p] = o.copy(value)
                elif dt is not None:
                    terms[name] = weight * dt * value
                else:
                    terms[name] = weight * value
                total = total + terms[name]
            if _ONLY_POSITIVE and clipped_pass:
                total = o.fmax(total, 0.0)
        for slot, value in enumerate(tracked):
            new = o.wide(value, _SLOTS[slot][0])
            ring = self._history[slot]
            self._history[slot] = _push(o, ring, new)
        return total, {name: terms[name] for name in TERMS}


def _factor(schedule, iterations, env_steps):
    """A curriculum's factor at the given progress (pbrsc's `Schedule::factor`)."""
    kind, measure, figures = schedule[0], schedule[1], schedule[2:]
    x = float(iterations if measure == "iteration" else env_steps)
    if kind == "ramp":
        start, end, before, after = figures
        t = min(max((x - start) / (end - start), 0.0), 1.0)
        return before + (after - before) * t
    at, before, after = figures
    return before if x < at else after


def _push(o, ring, new):
    """The ring with `new` as lag 1 and every older value one step further."""
    if o.torch:
        return o.xp.cat([new[None], ring[:-1]], dim=0)
    return o.xp.concatenate([new[None], ring[:-1]], axis=0)
