"""Convert any clip ``open_clip`` reads (KITTI raw, KITTI scene flow, casnav) into a casnav clip.

Ground truth is kept part by part when the result stays conforming: a frame without disparity
gets an all-unknown disparity map (0 = unknown in the spec); moving ids and objects are kept only
when every frame has them (an absent map cannot be written as "unknown": 0 means static), and the
dropped parts are returned as notes.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from casnav.io.clip import Clip, ClipWriter, open_clip
from casnav.types import FrameGT, StereoFrame


@dataclass(frozen=True)
class ConvertResult:
    """frames: frames written. notes: what could not be carried over, for the user."""

    frames: int
    notes: tuple[str, ...] = field(default_factory=tuple)


def _gt_parts(clip, n: int) -> tuple[bool, bool, bool, list[str]]:
    """Which gt parts to write: (disparity, moving, objects) and notes on what is dropped."""
    if not clip.has_gt:
        return False, False, False, []
    has = np.zeros((n, 3), bool)
    # a casnav clip carries the same gt parts in every frame (spec v1): look at one frame only
    scan = range(min(n, 1)) if isinstance(clip, Clip) else range(n)
    for i in scan:
        g = clip.frame(i).gt
        if g is not None:
            has[i] = (g.disparity_px is not None, g.moving_ids is not None, g.objects is not None)
    if isinstance(clip, Clip) and n:
        has[:] = has[0]
    notes = []
    keep = [bool(has[:, 0].any()), bool(has[:, 1].all()), bool(has[:, 2].all())]
    for k, name in ((1, "moving ids"), (2, "objects")):
        if has[:, k].any() and not keep[k]:
            frames = np.flatnonzero(has[:, k]).tolist()
            notes.append(f"gt {name} exist only for frame(s) {frames} of {n}: not converted "
                         "(open the source with open_clip to use them)")
    if keep[0] and not has[:, 0].all():
        notes.append(f"gt disparity missing in {int((~has[:, 0]).sum())} frame(s): written as unknown (0)")
    return keep[0], keep[1], keep[2], notes


def convert_clip(src: str | os.PathLike, out: str | os.PathLike, *, overwrite: bool = False,
                 max_frames: int | None = None, progress: Callable[[int, int], None] | None = None,
                 **open_kwargs) -> ConvertResult:
    """Write the clip at ``src`` (any layout open_clip knows; ``open_kwargs`` e.g. ``scene=3``)
    as a rectified casnav clip at ``out``. progress(done, total) is called after each frame."""
    clip = open_clip(src, **open_kwargs)
    n = len(clip) if max_frames is None else min(len(clip), int(max_frames))
    keep_d, keep_m, keep_o, notes = _gt_parts(clip, n)
    w, h = clip.size
    with ClipWriter(out, clip.fps, clip.rig, source=clip.source or str(src), rectified=True,
                    overwrite=overwrite, meta_extra={"converted_from": str(src)}) as wr:
        for i in range(n):
            f = clip.frame(i)
            gt = None
            if keep_d or keep_m or keep_o:
                g = f.gt or FrameGT()
                disp = g.disparity_px if g.disparity_px is not None else np.full((h, w), np.nan, np.float32)
                gt = FrameGT(disparity_px=disp if keep_d else None,
                             moving_ids=g.moving_ids if keep_m else None,
                             objects=g.objects if keep_o else None)
            wr.write(StereoFrame(index=i, t_s=f.t_s, left=f.left, right=f.right, gt=gt,
                                 right_offset_s=f.right_offset_s))
            if progress is not None:
                progress(i + 1, n)
    return ConvertResult(frames=n, notes=tuple(notes))
