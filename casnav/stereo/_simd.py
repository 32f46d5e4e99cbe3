"""Explicit vectors of ``LANES`` float32 or int16 elements for the numba kernels (a numba
extension: one type and a few intrinsics, pure llvmlite IR).

Why: the DP kernels loop over 16 scanlines (lanes) per step, and over the 64–80 rows of a
sub-band. LLVM unrolls a 16-trip loop fully and then cannot vectorise the straight-line code (it
cannot prove that the loads of one row and the stores of the next do not overlap); a loop of
runtime length skips its vector body when it is shorter than that body (32 float32 or 64 int16
elements per trip) and runs the rest element by element. One (column, disparity) step of the
forward pass cost ~85 cycles instead of ~10 that way. A vector value lives in registers; loads
and stores name their array and flat element offset, so no aliasing question arises.

Semantics are those of the scalar code they replace: ``vmin``/``vmax`` are ``a if a < b else b``
/ ``a if a > b else b`` (the kernels' values are never NaN); float32 ``vadd``/``vsub``/``vmul``
round like float32 scalar arithmetic (every sum in the kernels is exact, so the bits are the
same); int16 ``vadd``/``vsub`` wrap like the scalar int16 casts (``_dp_kernels.like``) they
replace. Arrays must be C-contiguous; offsets are in elements, and the caller keeps
``offset + LANES`` inside the array (no checks: these are the kernels' inner loops).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.extending import intrinsic, models, register_model

LANES = 16  # elements of one vector: the DP kernels' scanlines per block


class LaneVectorType(types.Type):
    """LANES values of one dtype (float32 or int16) held as one LLVM vector."""

    def __init__(self, dtype):
        self.dtype = dtype
        super().__init__(name=f"{dtype}x{LANES}")


f32v = LaneVectorType(types.float32)
i16v = LaneVectorType(types.int16)
_VECTORS = {types.float32: f32v, types.int16: i16v}


@register_model(LaneVectorType)
class _LaneVectorModel(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        element = ir.FloatType() if fe_type.dtype == types.float32 else ir.IntType(16)
        super().__init__(dmm, fe_type, ir.VectorType(element, LANES))


def _is_float(vty):
    return vty.dtype == types.float32


def _lane_array(arr):
    """The vector type of a C-contiguous float32/int16 array's elements, or None."""
    if isinstance(arr, types.Array) and arr.layout == "C":
        return _VECTORS.get(arr.dtype)
    return None


def _vector_pointer(context, builder, arrty, arr, offset_ty, offset, vty):
    """Pointer to LANES elements of the array's flat data from element ``offset``."""
    ary = context.make_array(arrty)(context, builder, arr)
    off = context.cast(builder, offset, offset_ty, types.intp)
    ptr = builder.gep(ary.data, [off])
    return builder.bitcast(ptr, context.get_value_type(vty).as_pointer())


@intrinsic
def vload(typingctx, arr, offset):
    """The LANES elements arr.flat[offset:offset + LANES], a vector of the array's dtype."""
    vty = _lane_array(arr)
    if vty is None or not isinstance(offset, types.Integer):
        return None

    def codegen(context, builder, sig, args):
        ptr = _vector_pointer(context, builder, sig.args[0], args[0], sig.args[1], args[1], vty)
        return builder.load(ptr, align=arr.dtype.bitwidth // 8)

    return vty(arr, offset), codegen


@intrinsic
def vstore(typingctx, arr, offset, v):
    """arr.flat[offset:offset + LANES] = v (a vector of the array's dtype)."""
    vty = _lane_array(arr)
    if vty is None or not isinstance(offset, types.Integer) or v != vty:
        return None

    def codegen(context, builder, sig, args):
        ptr = _vector_pointer(context, builder, sig.args[0], args[0], sig.args[1], args[1], vty)
        builder.store(args[2], ptr, align=arr.dtype.bitwidth // 8)
        return context.get_dummy_value()

    return types.none(arr, offset, v), codegen


@intrinsic
def vfloat(typingctx, v):
    """The float32 vector of v's values (int16 converted exactly; float32 unchanged)."""
    if not isinstance(v, LaneVectorType):
        return None

    def codegen(context, builder, sig, args):
        if _is_float(v):
            return args[0]
        return builder.sitofp(args[0], context.get_value_type(f32v))

    return f32v(v), codegen


@intrinsic
def vsplat(typingctx, x):
    """A float32 vector of LANES copies of the scalar x."""
    if not isinstance(x, (types.Float, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        s = context.cast(builder, args[0], sig.args[0], types.float32)
        vt = context.get_value_type(f32v)
        undef = ir.Constant(vt, ir.Undefined)
        one = builder.insert_element(undef, s, ir.Constant(ir.IntType(32), 0))
        return builder.shuffle_vector(one, undef, ir.Constant(ir.VectorType(ir.IntType(32), LANES), [0] * LANES))

    return f32v(x), codegen


@intrinsic
def vzero(typingctx, v):
    """A vector of zeros of v's type."""
    if not isinstance(v, LaneVectorType):
        return None

    def codegen(context, builder, sig, args):
        vt = context.get_value_type(v)
        return ir.Constant(vt, [0.0 if _is_float(v) else 0] * LANES)

    return v(v), codegen


def _binary(name, float_op, int_op):
    """An elementwise intrinsic of two vectors of one type."""

    def typer(typingctx, a, b):
        if not (isinstance(a, LaneVectorType) and a == b):
            return None

        def codegen(context, builder, sig, args):
            op = float_op if _is_float(a) else int_op
            return op(builder, args[0], args[1])

        return a(a, b), codegen

    typer.__name__ = name
    return intrinsic(typer)


def _select(pred_float, pred_int):
    def float_op(builder, x, y):
        return builder.select(builder.fcmp_ordered(pred_float, x, y), x, y)

    def int_op(builder, x, y):
        return builder.select(builder.icmp_signed(pred_int, x, y), x, y)

    return float_op, int_op


vmin = _binary("vmin", *_select("<", "<"))
vmin.__doc__ = "Elementwise a if a < b else b."
vmax = _binary("vmax", *_select(">", ">"))
vmax.__doc__ = "Elementwise a if a > b else b."
vadd = _binary("vadd", lambda b, x, y: b.fadd(x, y), lambda b, x, y: b.add(x, y))
vadd.__doc__ = "Elementwise a + b (int16 wraps)."
vsub = _binary("vsub", lambda b, x, y: b.fsub(x, y), lambda b, x, y: b.sub(x, y))
vsub.__doc__ = "Elementwise a - b (int16 wraps)."
vmul = _binary("vmul", lambda b, x, y: b.fmul(x, y), lambda b, x, y: b.mul(x, y))
vmul.__doc__ = "Elementwise a * b (int16 wraps)."


@intrinsic
def vlane(typingctx, v, i):
    """Element i of the vector v (a scalar of its dtype)."""
    if not (isinstance(v, LaneVectorType) and isinstance(i, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        idx = context.cast(builder, args[1], sig.args[1], types.int32)
        return builder.extract_element(args[0], idx)

    return v.dtype(v, i), codegen
