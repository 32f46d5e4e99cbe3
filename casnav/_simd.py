"""Explicit vectors of ``LANES`` float32, float64, int16, int32 or uint8 elements for the
numba kernels (a numba extension: one type and a few intrinsics, pure llvmlite IR).

Why: the DP kernels loop over 16 scanlines (lanes) per step, and over the 64–80 rows of a
sub-band. LLVM unrolls a 16-trip loop fully and then cannot vectorise the straight-line code (it
cannot prove that the loads of one row and the stores of the next do not overlap); a loop of
runtime length skips its vector body when it is shorter than that body (32 float32 or 64 int16
elements per trip) and runs the rest element by element. One (column, disparity) step of the
forward pass cost 75–175 cycles that way, about 30 on these vectors. A vector value lives in
registers; loads and stores name their array and flat element offset, so no aliasing question
arises. The LK kernel (``casnav.motion._lk_kernels``) runs its window rows on them too.

Semantics are those of the scalar code they replace: ``vmin``/``vmax`` are ``a if a < b else b``
/ ``a if a > b else b`` (the kernels' values are never NaN); float32 ``vadd``/``vsub``/``vmul``
round like float32 scalar arithmetic (every sum in the kernels is exact, so the bits are the
same); int16 ``vadd``/``vsub`` wrap like the scalar int16 casts (``_dp_kernels.like``) they
replace; int32 ones wrap likewise (no kernel gets near it). float64 vectors hold what the scalar
code computed in double precision (numba widens int·float32 to float64). Comparisons (``vlt``,
``vgt``, ``vle``, ``veq``) give a mask, ``vwhere`` selects by it. uint8 vectors are for storing
flags: loads, stores, ``vfill`` and ``vwhere`` only. Arrays must be C-contiguous; offsets are in
elements, and the caller keeps ``offset + LANES`` (for ``vgather``, every offset + index)
inside the array (no checks: these are the kernels' inner loops).
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.extending import intrinsic, models, register_model

LANES = 16  # elements of one vector: the DP kernels' scanlines per block


class LaneVectorType(types.Type):
    """LANES values of one dtype (float32, float64, int16, int32, uint8, or boolean: a mask) held
    as one LLVM vector."""

    def __init__(self, dtype):
        self.dtype = dtype
        super().__init__(name=f"{dtype}x{LANES}")


f32v = LaneVectorType(types.float32)
f64v = LaneVectorType(types.float64)
i16v = LaneVectorType(types.int16)
i32v = LaneVectorType(types.int32)
u8v = LaneVectorType(types.uint8)
mask = LaneVectorType(types.boolean)
_VECTORS = {types.float32: f32v, types.float64: f64v, types.int16: i16v, types.int32: i32v, types.uint8: u8v}
_ARITHMETIC = (f32v, f64v, i16v, i32v)  # the vectors with min, max, add, sub, mul and comparisons


@register_model(LaneVectorType)
class _LaneVectorModel(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        if fe_type.dtype == types.float32:
            element = ir.FloatType()
        elif fe_type.dtype == types.float64:
            element = ir.DoubleType()
        else:
            element = ir.IntType(1 if fe_type.dtype == types.boolean else fe_type.dtype.bitwidth)
        super().__init__(dmm, fe_type, ir.VectorType(element, LANES))


def _is_float(vty):
    return vty.dtype in (types.float32, types.float64)


def _lane_array(arr):
    """The vector type of a C-contiguous array's elements (float32, float64, int16, int32 or
    uint8), or None."""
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
def vgather(typingctx, arr, offset, index):
    """The elements arr.flat[offset + index[l]] for each lane l (index: an int32 vector), a vector
    of the array's dtype."""
    vty = _lane_array(arr)
    if vty is None or not isinstance(offset, types.Integer) or index != i32v:
        return None

    def codegen(context, builder, sig, args):
        arrty, offty, _ = sig.args
        ary = context.make_array(arrty)(context, builder, args[0])
        base = builder.gep(ary.data, [context.cast(builder, args[1], offty, types.intp)])
        out = ir.Constant(context.get_value_type(vty), ir.Undefined)
        for lane in range(LANES):
            k = ir.Constant(ir.IntType(32), lane)
            i = builder.sext(builder.extract_element(args[2], k), context.get_value_type(types.intp))
            out = builder.insert_element(out, builder.load(builder.gep(base, [i])), k)
        return out

    return vty(arr, offset, index), codegen


@intrinsic
def vfloat(typingctx, v):
    """The float32 vector of v's values (int16 and int32 converted: exactly below 2^24; float64
    rounded to nearest; float32 unchanged)."""
    return _convert(v, f32v)


@intrinsic
def vdouble(typingctx, v):
    """The float64 vector of v's values (exact)."""
    return _convert(v, f64v)


def _convert(v, to):
    if v not in _ARITHMETIC:
        return None

    def codegen(context, builder, sig, args):
        target = context.get_value_type(to)
        if v == to:
            return args[0]
        if not _is_float(v):
            return builder.sitofp(args[0], target)
        if v == f32v:
            return builder.fpext(args[0], target)
        return builder.fptrunc(args[0], target)

    return to(v), codegen


def _broadcast(context, builder, value, from_ty, vty):
    """LANES copies of the scalar ``value`` (numba type from_ty) as a vector of type vty."""
    s = context.cast(builder, value, from_ty, vty.dtype)
    undef = ir.Constant(context.get_value_type(vty), ir.Undefined)
    one = builder.insert_element(undef, s, ir.Constant(ir.IntType(32), 0))
    return builder.shuffle_vector(one, undef, ir.Constant(ir.VectorType(ir.IntType(32), LANES), [0] * LANES))


@intrinsic
def vsplat(typingctx, x):
    """A float32 vector of LANES copies of the scalar x."""
    if not isinstance(x, (types.Float, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        return _broadcast(context, builder, args[0], sig.args[0], f32v)

    return f32v(x), codegen


@intrinsic
def vfill(typingctx, x, arr):
    """A vector of LANES copies of the scalar x in the dtype of the array ``arr``."""
    vty = _lane_array(arr)
    if vty is None or not isinstance(x, (types.Float, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        return _broadcast(context, builder, args[0], sig.args[0], vty)

    return vty(x, arr), codegen


@intrinsic
def vlike(typingctx, x, v):
    """A vector of v's type with LANES copies of the scalar x."""
    if not (isinstance(v, LaneVectorType) and v != mask and isinstance(x, (types.Float, types.Integer))):
        return None

    def codegen(context, builder, sig, args):
        return _broadcast(context, builder, args[0], sig.args[0], v)

    return v(x, v), codegen


@intrinsic
def viota(typingctx):
    """The int32 vector 0, 1, ..., LANES − 1 (each lane's own index)."""

    def codegen(context, builder, sig, args):
        return ir.Constant(context.get_value_type(i32v), list(range(LANES)))

    return i32v(), codegen


@intrinsic
def vzero(typingctx, v):
    """A vector of zeros of v's type."""
    if v not in _ARITHMETIC:
        return None

    def codegen(context, builder, sig, args):
        vt = context.get_value_type(v)
        return ir.Constant(vt, [0.0 if _is_float(v) else 0] * LANES)

    return v(v), codegen


def _binary(name, float_op, int_op, result=None):
    """An elementwise intrinsic of two vectors of one arithmetic type; its result has their
    type, or ``result``."""

    def typer(typingctx, a, b):
        if not (a in _ARITHMETIC and a == b) or (int_op is None and not _is_float(a)):
            return None

        def codegen(context, builder, sig, args):
            op = float_op if _is_float(a) else int_op
            return op(builder, args[0], args[1])

        return (result or a)(a, b), codegen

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
vdiv = _binary("vdiv", lambda b, x, y: b.fdiv(x, y), None)
vdiv.__doc__ = "Elementwise a / b (floats only)."


def _compare(name, pred):
    return _binary(name, lambda b, x, y: b.fcmp_ordered(pred, x, y), lambda b, x, y: b.icmp_signed(pred, x, y),
                   result=mask)


vlt = _compare("vlt", "<")
vlt.__doc__ = "The mask a < b."
vgt = _compare("vgt", ">")
vgt.__doc__ = "The mask a > b."
vle = _compare("vle", "<=")
vle.__doc__ = "The mask a <= b."
veq = _compare("veq", "==")
veq.__doc__ = "The mask a == b."


@intrinsic
def vand(typingctx, a, b):
    """The mask a and b."""
    if not (a == mask and b == mask):
        return None

    def codegen(context, builder, sig, args):
        return builder.and_(args[0], args[1])

    return mask(a, b), codegen


@intrinsic
def vwhere(typingctx, m, a, b):
    """Elementwise a where the mask m is set, else b (vectors of one type)."""
    if not (m == mask and isinstance(a, LaneVectorType) and a == b and a != mask):
        return None

    def codegen(context, builder, sig, args):
        return builder.select(args[0], args[1], args[2])

    return a(m, a, b), codegen


@intrinsic
def vlane(typingctx, v, i):
    """Element i of the vector v (a scalar of its dtype)."""
    if not (isinstance(v, LaneVectorType) and isinstance(i, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        idx = context.cast(builder, args[1], sig.args[1], types.int32)
        return builder.extract_element(args[0], idx)

    return v.dtype(v, i), codegen


@intrinsic
def vsum(typingctx, v):
    """The sum of v's lanes, a scalar of its dtype, added in halves: lane l + LANES/2 onto lane l,
    then l + LANES/4 onto l, and so on (floats round in that order; integers wrap)."""
    if v not in _ARITHMETIC:
        return None

    def codegen(context, builder, sig, args):
        x, n = args[0], LANES
        while n > 1:
            h = n // 2
            lo = builder.shuffle_vector(x, x, ir.Constant(ir.VectorType(ir.IntType(32), h), list(range(h))))
            hi = builder.shuffle_vector(x, x, ir.Constant(ir.VectorType(ir.IntType(32), h), list(range(h, n))))
            x = builder.fadd(lo, hi) if _is_float(v) else builder.add(lo, hi)
            n = h
        return builder.extract_element(x, ir.Constant(ir.IntType(32), 0))

    return v.dtype(v), codegen
