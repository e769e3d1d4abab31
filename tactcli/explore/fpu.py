"""Flush-to-zero for the compiled replay loop (x86 MXCSR; a no-op elsewhere).

The loop keeps beliefs in float32. Classes far from the evidence shrink below
float32's smallest normal number within a few taps, and arithmetic on such
subnormal values is ~20x slower on x86. With flush-to-zero and denormals-are-zero
set, they count as 0, which changes no decision: a class at 1e-38 of the belief
cannot win within a decision's tap budget. The compiled loop sets both for its own
run and restores the caller's control word on return.
"""

from __future__ import annotations

import platform

import numba as nb
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

#: MXCSR's flush-to-zero (bit 15) and denormals-are-zero (bit 6).
FTZ_DAZ = np.uint32(0x8040)
X86 = platform.machine().lower() in ("x86_64", "amd64", "i386", "i686")


def _csr_call(builder: ir.IRBuilder, name: str, ptr: ir.Value) -> None:
    i8p = ir.IntType(8).as_pointer()
    fn = builder.module.declare_intrinsic(name, fnty=ir.FunctionType(ir.VoidType(), [i8p]))
    builder.call(fn, [builder.bitcast(ptr, i8p)])


if X86:

    @intrinsic
    def _stmxcsr(typingctx):  # type: ignore[no-untyped-def]
        """The x86 floating-point control word (MXCSR)."""

        def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
            ptr = builder.alloca(ir.IntType(32))
            _csr_call(builder, "llvm.x86.sse.stmxcsr", ptr)
            return builder.load(ptr)

        return types.uint32(), codegen

    @intrinsic
    def _ldmxcsr(typingctx, value):  # type: ignore[no-untyped-def]
        """Load `value` into MXCSR."""

        def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
            ptr = builder.alloca(ir.IntType(32))
            builder.store(args[0], ptr)
            _csr_call(builder, "llvm.x86.sse.ldmxcsr", ptr)
            return context.get_dummy_value()

        return types.void(types.uint32), codegen

    @nb.njit(cache=True)
    def get_csr() -> np.uint32:
        return _stmxcsr()  # type: ignore[call-arg]

    @nb.njit(cache=True)
    def set_csr(value: np.uint32) -> None:
        _ldmxcsr(value)  # type: ignore[call-arg]

else:  # other CPUs: the loop runs with the default (gradual underflow), just slower

    @nb.njit(cache=True)
    def get_csr() -> np.uint32:
        return np.uint32(0)

    @nb.njit(cache=True)
    def set_csr(value: np.uint32) -> None:
        return None
