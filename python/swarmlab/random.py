"""Counter-based random numbers for controllers: a draw is a pure function of (seed, robot,
tick, stream), computed for a whole block at once with numpy. A robot's draws are then the
same whichever process drives it, and a restarted agent needs no generator state to resume.
(It is not the Rust agents' ChaCha stream: a Python port of a Rust model is not bit-exact.)
"""

import numpy as np

_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_GOLDEN = 0x9E3779B97F4A7C15
_MASK = (1 << 64) - 1
_S30, _S27, _S31, _S11 = (np.uint64(k) for k in (30, 27, 31, 11))


def _mix(x):
    """splitmix64's finaliser, element-wise on a uint64 array (wrapping arithmetic)."""
    x = (x ^ (x >> _S30)) * _M1
    x = (x ^ (x >> _S27)) * _M2
    return x ^ (x >> _S31)


def _key(seed, tick):
    return np.uint64((seed * _GOLDEN + tick) & _MASK)


def _base(robots, streams):
    r = np.asarray(robots, dtype=np.uint64)
    s = (np.asarray(streams, dtype=np.uint64) * np.uint64(_GOLDEN))[:, None]
    return _mix(r[None, :] + s)


def _unit(b):
    return ((b >> _S11).astype(np.float64) + 0.5) * 2.0**-53


def _box_muller(u, n):
    return np.sqrt(-2.0 * np.log(u[:n])) * np.cos(2.0 * np.pi * u[n:])


class Draws:
    """The same draws as `bits`, `uniform` and `normal`, for one block's robots and fixed
    streams, with the per-robot part of the hash computed once (a controller's per-tick
    draws then cost a few numpy operations)."""

    def __init__(self, seed, robots, streams=(0,)):
        k = np.asarray(streams, dtype=np.uint64)
        self.seed, self.n = seed, len(k)
        self.base = _base(robots, k)
        self.normal_base = _base(robots, np.concatenate([2 * k, 2 * k + 1]))

    def uniform(self, tick):
        """Uniform in (0, 1), shape (streams, robots), as `uniform(seed, robots, tick, streams)`."""
        return _unit(_mix(self.base ^ _key(self.seed, tick)))

    def normal(self, tick):
        """Standard normal, as `normal(seed, robots, tick, streams)`."""
        return _box_muller(_unit(_mix(self.normal_base ^ _key(self.seed, tick))), self.n)


def bits(seed, robots, tick, streams=(0,)):
    """uint64 draws, shape (len(streams), len(robots)), for `tick`: row i is stream
    `streams[i]`, column j robot `robots[j]` (an array of ids)."""
    return _mix(_base(robots, streams) ^ _key(seed, tick))


def uniform(seed, robots, tick, streams=(0,)):
    """Uniform in (0, 1), shape (len(streams), len(robots))."""
    return _unit(bits(seed, robots, tick, streams))


def normal(seed, robots, tick, streams=(0,)):
    """Standard normal, shape (len(streams), len(robots)) (Box-Muller, each stream k drawing
    two uniforms from streams 2k and 2k+1)."""
    k = np.asarray(streams, dtype=np.uint64)
    return _box_muller(uniform(seed, robots, tick, np.concatenate([2 * k, 2 * k + 1])), len(k))
