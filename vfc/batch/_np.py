"""numpy entry points the batch tick calls hundreds of times, without their Python-level wrappers.

Each is the C function (or ufunc) numpy's public name ends up in, so the result is the same; only the
dispatch around it is skipped (measured at 500 elements: count_nonzero 0.18 us instead of 0.73,
copyto 0.31 instead of 0.80, the clip ufunc 1.8 instead of about 5 through np.clip's layers). Where a
numpy version lacks one, the public function is used.
"""

from __future__ import annotations

import numpy as np

_core = getattr(np, "_core", None) or getattr(np, "core", None)
_multiarray = getattr(_core, "multiarray", None)
_umath = getattr(_core, "umath", None)

# np.count_nonzero(a) for axis=None is multiarray.count_nonzero(a) after a Python-level check.
nnz = getattr(_multiarray, "count_nonzero", None) or np.count_nonzero
# np.copyto is an array-function dispatcher around the C copyto.
copyto = getattr(np.copyto, "_implementation", None) or np.copyto
# numpy's clip ufunc (np.clip wraps it in three Python layers); the same loop. clip(a, lo, hi, out).
clip = getattr(_umath, "clip", None) or (lambda a, lo, hi, out: np.clip(a, lo, hi, out=out))
