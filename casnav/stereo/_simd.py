"""Explicit float32 vectors of ``LANES`` elements for the numba kernels (numba extension: a type
and a few intrinsics, pure llvmlite IR).

Why: the DP kernels loop over 16 scanlines (lanes) per step. LLVM unrolls a 16-trip loop fully
and then cannot vectorise the straight-line code, since it cannot prove that the loads of one
row and the stores of the next do not overlap; a runtime-length loop of 16 skips its vector body
(made for 32 elements per trip) and runs scalar. Either way one (column, disparity) step of the
forward pass cost ~85 cycles instead of ~10. A value of type ``f32v`` lives in vector registers;
loads and stores name their array and flat element offset, so no aliasing question arises.

Semantics are those of the scalar float32 code they replace: ``vmin`` is ``a if a < b else b``
(the kernels' costs are never NaN), ``vadd``/``vsub``/``vmul`` round like float32 scalar arithmetic (every
sum in the kernels is exact, so fused or not gives the same bits). Arrays must be C-contiguous;
offsets are in elements, and the caller keeps ``offset + LANES`` inside the array (no checks:
this is the kernels' inner loop).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.extending import intrinsic, models, register_model

LANES = 16  # elements of one vector: the DP kernels' scanlines per block


class F32VectorType(types.Type):
    """LANES float32 values held as one LLVM vector."""

    def __init__(self):
        super().__init__(name=f"f32x{LANES}")


f32v = F32VectorType()
_LL_VEC = ir.VectorType(ir.FloatType(), LANES)


@register_model(F32VectorType)
class _F32VectorModel(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, _LL_VEC)


def _element_pointer(context, builder, arrty, arr, offset):
    """Pointer to element ``offset`` of the (C-contiguous) array's flat data."""
    ary = context.make_array(arrty)(context, builder, arr)
    return builder.gep(ary.data, [offset])


def _check_array(arr, dtypes):
    return isinstance(arr, types.Array) and arr.layout == "C" and arr.dtype in dtypes


@intrinsic
def vload(typingctx, arr, offset):
    """The LANES elements arr.flat[offset:offset + LANES] as a float32 vector (int16 arrays are
    converted exactly)."""
    if not (_check_array(arr, (types.float32, types.int16)) and isinstance(offset, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        arrty, offty = sig.args
        off = context.cast(builder, args[1], offty, types.intp)
        ptr = _element_pointer(context, builder, arrty, args[0], off)
        if arrty.dtype == types.float32:
            vptr = builder.bitcast(ptr, _LL_VEC.as_pointer())
            return builder.load(vptr, align=4)
        ivec = ir.VectorType(ir.IntType(16), LANES)
        vptr = builder.bitcast(ptr, ivec.as_pointer())
        return builder.sitofp(builder.load(vptr, align=2), _LL_VEC)

    return f32v(arr, offset), codegen


@intrinsic
def vstore(typingctx, arr, offset, v):
    """arr.flat[offset:offset + LANES] = v (float32 array)."""
    if not (_check_array(arr, (types.float32,)) and isinstance(offset, types.Integer) and v == f32v):
        return None

    def codegen(context, builder, sig, args):
        arrty, offty, _ = sig.args
        off = context.cast(builder, args[1], offty, types.intp)
        ptr = _element_pointer(context, builder, arrty, args[0], off)
        builder.store(args[2], builder.bitcast(ptr, _LL_VEC.as_pointer()), align=4)
        return context.get_dummy_value()

    return types.none(arr, offset, v), codegen


@intrinsic
def vsplat(typingctx, x):
    """A vector of LANES copies of the float32 scalar x."""
    if not isinstance(x, types.Float):
        return None

    def codegen(context, builder, sig, args):
        s = context.cast(builder, args[0], sig.args[0], types.float32)
        undef = ir.Constant(_LL_VEC, ir.Undefined)
        v = builder.insert_element(undef, s, ir.Constant(ir.IntType(32), 0))
        zeros = ir.Constant(ir.VectorType(ir.IntType(32), LANES), [0] * LANES)
        return builder.shuffle_vector(v, undef, zeros)

    return f32v(x), codegen


@intrinsic
def vmin(typingctx, a, b):
    """Elementwise a if a < b else b."""
    if not (a == f32v and b == f32v):
        return None

    def codegen(context, builder, sig, args):
        x, y = args
        return builder.select(builder.fcmp_ordered("<", x, y), x, y)

    return f32v(a, b), codegen


@intrinsic
def vadd(typingctx, a, b):
    """Elementwise a + b."""
    if not (a == f32v and b == f32v):
        return None

    def codegen(context, builder, sig, args):
        return builder.fadd(args[0], args[1])

    return f32v(a, b), codegen


@intrinsic
def vsub(typingctx, a, b):
    """Elementwise a - b."""
    if not (a == f32v and b == f32v):
        return None

    def codegen(context, builder, sig, args):
        return builder.fsub(args[0], args[1])

    return f32v(a, b), codegen


@intrinsic
def vmul(typingctx, a, b):
    """Elementwise a * b."""
    if not (a == f32v and b == f32v):
        return None

    def codegen(context, builder, sig, args):
        return builder.fmul(args[0], args[1])

    return f32v(a, b), codegen


@intrinsic
def vlane(typingctx, v, i):
    """Element i of the vector v (float32)."""
    if not (v == f32v and isinstance(i, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        idx = context.cast(builder, args[1], sig.args[1], types.int32)
        return builder.extract_element(args[0], idx)

    return types.float32(v, i), codegen

