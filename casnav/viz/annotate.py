"""Drawing of one processed frame for the annotated replay video.

Boxes with id, depth and time to contact (the sonified ``nearest`` object highlighted), the
tracked points (moving ones in red), optional ground-truth boxes (thin white), and a colour
disparity inset in the top-right corner.
"""

from __future__ import annotations

import cv2
import numpy as np

from casnav.types import FrameGT, FrameResult, StereoFrame

INSET_SCALE = 0.33  # inset width / image width
NEAREST_BGR = (0, 0, 255)
OBJECT_BGR = (0, 200, 255)
GT_BGR = (255, 255, 255)
MOVING_POINT_BGR = (0, 0, 255)
STATIC_POINT_BGR = (0, 255, 0)
VIEW_BLOCKED_BGR = (0, 140, 255)
VIEW_BLOCKED_TEXT = "CAMERA SEES NOTHING"
FONT = cv2.FONT_HERSHEY_SIMPLEX


def _colorize(disparity_px: np.ndarray, max_disp: float) -> np.ndarray:
    from casnav.viz.disparity import colorize_disparity

    return colorize_disparity(disparity_px, max_disp)


def _label(img: np.ndarray, text: str, org: tuple[int, int], color, scale: float) -> None:
    x, y = org
    (tw, th), base = cv2.getTextSize(text, FONT, scale, 1)
    y = max(th + 1, y)
    cv2.rectangle(img, (x, y - th - 2), (x + tw + 2, y + base - 1), (0, 0, 0), -1)
    cv2.putText(img, text, (x + 1, y - 1), FONT, scale, color, 1, cv2.LINE_AA)


def annotate(frame: StereoFrame, result: FrameResult, gt: FrameGT | None = None,
             max_disp: float | None = None, scale: int = 2) -> np.ndarray:
    """Return an annotated BGR image ((H·scale, W·scale, 3) uint8) of ``frame`` with ``result``.

    scale: integer upscaling so small (320×240) frames stay legible in a video.
    max_disp: disparity of the inset's brightest colour, px (default: the 99th percentile).
    """
    base = frame.left if frame.left.ndim == 3 else cv2.cvtColor(frame.left, cv2.COLOR_GRAY2BGR)
    img = cv2.resize(base, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    font_scale = 0.4 * scale / 2 + 0.1

    if result.mask is not None and result.mask.any():
        m = cv2.resize((result.mask > 0).astype(np.uint8), (img.shape[1], img.shape[0]),
                       interpolation=cv2.INTER_NEAREST).astype(bool)
        tint = img.copy()
        tint[m] = (0.5 * tint[m] + 0.5 * np.array(OBJECT_BGR)).astype(np.uint8)
        img = tint

    if gt is not None and gt.objects:
        for o in gt.objects:
            if not o.moving:
                continue
            x0, y0, x1, y1 = (int(v * scale) for v in o.box)
            cv2.rectangle(img, (x0, y0), (x1 - 1, y1 - 1), GT_BGR, 1, cv2.LINE_AA)

    if result.motion is not None and len(result.motion.points_px):
        pts = result.motion.points_px * scale
        for (x, y), mv in zip(pts, result.motion.moving):
            cv2.circle(img, (int(x), int(y)), 2 if mv else 1,
                       MOVING_POINT_BGR if mv else STATIC_POINT_BGR, -1, cv2.LINE_AA)

    for o in result.objects:
        color = NEAREST_BGR if o.id == result.nearest else OBJECT_BGR
        x0, y0, x1, y1 = (int(v * scale) for v in o.box)
        cv2.rectangle(img, (x0, y0), (x1 - 1, y1 - 1), color, 2 if o.id == result.nearest else 1,
                      cv2.LINE_AA)
        text = f"#{o.id} {o.depth_m:.1f}m"
        if o.ttc_s is not None:
            text += f" TTC {o.ttc_s:.1f}s"
        elif o.approaching:
            text += " approaching"
        _label(img, text, (x0, y0 - 3), color, font_scale)

    if result.depth is not None:
        d = result.depth.disparity_px
        md = max_disp
        if md is None:
            finite = d[np.isfinite(d)]
            md = float(np.percentile(finite, 99)) if finite.size else 1.0
        inset = _colorize(d, max(md, 1.0))
        iw = int(img.shape[1] * INSET_SCALE)
        ih = int(round(iw * d.shape[0] / d.shape[1]))
        inset = cv2.resize(inset, (iw, ih), interpolation=cv2.INTER_NEAREST)
        img[:ih, img.shape[1] - iw:] = inset
        cv2.rectangle(img, (img.shape[1] - iw, 0), (img.shape[1] - 1, ih - 1), (255, 255, 255), 1)

    if result.view_blocked:  # (casnav.motion.view: the wearer hears "view blocked")
        _label(img, VIEW_BLOCKED_TEXT, (4, 0), VIEW_BLOCKED_BGR, 2 * font_scale)  # (top left)
    status = f"frame {result.index}  t={result.t_s:.2f}s  {result.latency_ms:.0f} ms"
    _label(img, status, (4, img.shape[0] - 6), (255, 255, 255), font_scale)
    return img
