"""A cache hint for the compiled sweeps: `prefetch(theta, row, column)`.

A sweep past the caches spends half or more of its time waiting for the rows of theta that
its backups read. The rows a backup will read are known a few rows of the sweep ahead
(they are the model's, not theta's), so the sweep asks for them early and the memory's
latency overlaps the backups in between. At the arm's 2,965,284 sets (theta 213 MB), timed
alternately, the factored parallel sweep with the hints took 0.43-0.71 of its time without
in processes of its own and 0.97 in the committed `fqi-mujoco bench` run (0.80 at 944,784
sets), as the machine's state varied; in the caches they only cost (1.08-1.27 there).

numba has no prefetch of its own, so this is LLVM's `llvm.prefetch` through
`numba.extending.intrinsic`. A prefetch is only a hint: it changes no value, and on an
address past the array's end it does nothing (LLVM defines it so; x86's PREFETCHT0 does
not fault), so no bounds are checked.
"""

from typing import Any

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["prefetch"]

_READ, _KEEP_IN_ALL_LEVELS, _DATA = 0, 3, 1  # llvm.prefetch's rw, locality, cache type.


@intrinsic
def prefetch(
  typingctx: object, array: types.Array, row: types.Integer, column: types.Integer
) -> Any:
  """Asks for the cache line that holds array[row, column] (a 2-D float array)."""
  if not (isinstance(array, types.Array) and array.ndim == 2):
    return None
  sig = types.void(array, row, column)

  def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
    array_type = signature.args[0]
    struct = context.make_array(array_type)(context, builder, args[0])
    indices = [
      context.cast(builder, value, kind, types.intp)
      for value, kind in zip(args[1:], signature.args[1:])
    ]
    pointer = cgutils.get_item_pointer(context, builder, array_type, struct, indices)
    byte = ir.IntType(8).as_pointer()
    i32 = ir.IntType(32)
    hint = cgutils.get_or_insert_function(
      builder.module, ir.FunctionType(ir.VoidType(), [byte, i32, i32, i32]), "llvm.prefetch.p0"
    )
    flags = [ir.Constant(i32, v) for v in (_READ, _KEEP_IN_ALL_LEVELS, _DATA)]
    builder.call(hint, [builder.bitcast(pointer, byte), *flags])
    return context.get_dummy_value()

  return sig, codegen
