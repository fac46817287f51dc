"""Standard normals of numpy's SFC64 generator, compiled.

numpy.random.Generator(SFC64).standard_normal(n, dtype=np.float32) costs
~9 ns a draw through numpy's per-call machinery; the same algorithm in a
kernel costs ~3.  `Sfc64Stream` takes over a Generator's SFC64 state and
draws the very same numbers, bit for bit, in the same order (tests compare
tens of millions of draws, tail and wedge cases included, with numpy's):

  SFC64 (Chris Doty-Humphrey's Small Fast Counting generator, as numpy has
  it): state s0, s1, s2, counter; next = s0 + s1 + counter++;
  s0 = s1 ^ (s1 >> 11); s1 = s2 + (s2 << 3); s2 = rotl(s2, 24) + next.
  A 32-bit draw takes the low half of a 64-bit one and keeps the high half
  for the next 32-bit draw (numpy's has_uint32 / uinteger).

  Single-precision normal: numpy's 256-layer ziggurat on one 32-bit draw
  (8 bits layer, 1 bit sign, 23 bits magnitude); the wedge test compares a
  float expression with exp(-x^2/2) in double, the tail (beyond r = 3.654)
  uses log1pf, as numpy's C does.  The layer tables are numpy's, as numba
  ships them.

The draw itself is kernels.py's (`_standard_normal_f32`, inlined): the
sensor triads' kernel draws its noise there too, sample by sample, the
generator's state in registers (kernels must not call another file's
kernels: jit.py).
"""

from __future__ import annotations

import numpy as np

from .kernels import STATE_WORDS, fill_standard_normal_f32


class Sfc64Stream:
    """A stream of single-precision standard normals, continuing the SFC64
    state of a numpy Generator (which is not advanced by it)."""

    def __init__(self, generator: np.random.Generator):
        bit_generator = generator.bit_generator
        if not isinstance(bit_generator, np.random.SFC64):
            raise TypeError(f"Sfc64Stream needs an SFC64 Generator, not {type(bit_generator).__name__}")
        st = bit_generator.state
        self.state = np.zeros(STATE_WORDS, dtype=np.uint64)
        self.state[:4] = st["state"]["state"]
        self.state[4] = st["has_uint32"]
        self.state[5] = st["uinteger"]

    def standard_normal_f32(self, n: int, out: np.ndarray | None = None) -> np.ndarray:
        """The next n draws (numpy's standard_normal(n, dtype=np.float32))."""
        if out is None:
            out = np.empty(n, dtype=np.float32)
        fill_standard_normal_f32(self.state, out[:n])
        return out[:n]
