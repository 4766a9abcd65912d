"""Frames → poses in the arena's frame (mm, degrees): the robots' markers and the beetle.

Our reading of the thesis' tracker (it describes none beyond "detects a landmark
installed on the artificial robot"), one frame at a time (:func:`track`):

1. **The platform.** The calibration (:mod:`briq.hw.homography`) maps pixels to mm.
   A frame whose platform is not light (the median grey over the platform's area
   below ``min_platform_grey``) has "no platform in view": every body is lost.
2. **The robots.** OpenCV's ArUco detector (``cv2.aruco.ArucoDetector``, sub-pixel
   corners) finds the markers; each robot id's four corners are mapped to mm, and
   :func:`briq.hw.layout.pose_from_corners` gives (x, y, heading). A marker whose
   side in mm is off ``layout.robot_mm`` by more than ``size_tolerance`` is
   refused ("wrong size": a misread or a marker lifted off the robot); a missing one
   is "not found".
3. **The insect.** Within the platform, off every robot's card (its square, ``card_margin_mm``
   wider, at the robot's pose), the pixels darker than ``dark_grey`` are the insect's candidates:
   the largest outer contour is the insect if its area is within ``area_range`` of
   the silhouette's (:func:`briq.hw.render.silhouette_area_mm2`); a blob that
   touches a robot's card (it may be partly under it) is placed by its end in view
   (:func:`anchored_centre`, from the outline's reach measured when the insect was
   last wholly in view, ``Memory.extent``), its front the last heading's end; with no
   recent whole sighting it is "against a robot" unless ``partial_area`` of the
   silhouette's area is in view. A second blob half as large is "two blobs". Its (x, y) is the contour's centroid
   (``cv2.moments``) in mm. Its body axis is the contour's principal axis (second
   moments); which end is the head is :func:`resolve_front_back`'s choice, from the
   darkness' skew along the axis (:func:`axis_skew`: the head and jaws are the thin
   end) or, when the skew is not clear, :func:`briq.geometry.contour.heading_from_contour`
   (the jaws that stick out of the outline), the last heading and the motion.

Lost and ambiguous detections are :class:`Lost` with the reason; nothing is guessed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np
import numpy.typing as npt

from briq.geometry.contour import ContourError, heading_from_contour
from briq.hw.homography import Calibration, CalibrationError, apply_homography, fit_homography
from briq.hw.layout import LAYOUT, Layout, corner_points, pose_from_corners, square
from briq.hw.render import silhouette_area_mm2, undistort


@dataclass(frozen=True, slots=True)
class Fix:
    """A body found: (x, y) in mm, its heading in degrees (None: not told, e.g. ambiguous)."""

    x: float
    y: float
    heading: float | None


@dataclass(frozen=True, slots=True)
class Lost:
    """A body not found, or found ambiguously: why."""

    reason: str


Seen = Fix | Lost


@dataclass(frozen=True, slots=True)
class Sighting:
    """One frame's detections: the insect, each robot (in ``layout.robot_ids``'s order)."""

    t: float
    insect: Seen
    robots: tuple[Seen, ...]


@dataclass(frozen=True, slots=True)
class Memory:
    """What the tracker keeps between frames: the insect's last fix and when it was, and
    how far its outline reaches (``extent``)."""

    insect: Fix | None = None
    t: float = -math.inf
    disputed: int = 0  # frames in a row the jaws have disagreed with the last heading
    robots: tuple[Fix | None, ...] = ()  # each robot's last fix (its search window's centre)
    robots_t: tuple[float, ...] = ()  # and when it was
    # how far the insect's outline reaches behind and ahead of its centre along its
    # heading (mm), measured on the last frame it was wholly in view
    extent: tuple[float, float] | None = None


@dataclass(frozen=True, slots=True)
class TrackerParams:
    """The tracker's thresholds (module docstring)."""

    dark_grey: int = 115
    min_platform_grey: int = 110
    area_range: tuple[float, float] = (0.5, 1.8)
    size_tolerance: float = 0.2
    card_margin_mm: float = 5.0  # beyond the card's edges, masked around a robot
    jaw_tolerance_deg: float = 50.0  # the jaws' direction within this of one end of the axis
    memory_s: float = 10.0  # the last heading counts this long
    motion_mm: float = 8.0  # a displacement this long tells the heading
    window_mm: float = 250.0  # a robot's marker is searched this far around its last fix first
    # a blob against a card, with no recent whole sighting, is the insect if this much is seen
    partial_area: float = 0.85
    min_skew: float = 0.08  # the darkness' skew (of unit mass) that tells the head, without jaws


def angle_between(a_deg: float, b_deg: float) -> float:
    """The unsigned angle between two directions, in [0, 180].

    >>> angle_between(350.0, 10.0), angle_between(0.0, 180.0)
    (20.0, 180.0)
    """
    d = (a_deg - b_deg) % 360.0
    return min(d, 360.0 - d)


def anchored_centre(
    points: npt.ArrayLike,
    centre: tuple[float, float],
    heading_deg: float,
    robot: tuple[float, float],
    extent: tuple[float, float],
) -> tuple[float, float]:
    """The centre of an insect whose one end is hidden under a robot's card, from its other.

    ``points`` outline the part in view (mm), ``centre`` is that part's centre and
    ``heading_deg`` the insect's heading; ``extent`` = (behind, ahead) is how far the
    whole outline reaches behind and ahead of the whole insect's centre along its
    heading (measured when it was last wholly in view). The end nearer the ``robot``
    is the hidden one: the other end's farthest point, moved back by its reach, is the
    centre along the heading; across it, the part's centre stays.

    >>> anchored_centre([[0.0, 0.0], [10.0, 3.0], [20.0, 0.0], [10.0, -3.0]], (10.0, 0.0),
    ...                 0.0, (60.0, 0.0), (30.0, 40.0))
    (30.0, 0.0)
    """
    behind, ahead = outline_extent(points, centre, heading_deg)
    a = math.radians(heading_deg)
    ux, uy = math.cos(a), math.sin(a)
    head_hidden = (robot[0] - centre[0]) * ux + (robot[1] - centre[1]) * uy > 0.0
    # the head under the card: the rear in view, and the other way round
    shift = extent[0] - behind if head_hidden else ahead - extent[1]
    return centre[0] + shift * ux, centre[1] + shift * uy


def hidden_end(robot: Fix, centre: tuple[float, float], axis_deg: float) -> int:
    """Which end of a blob along ``axis_deg`` a ``robot`` touching it hides: +1 the end the
    axis points to, −1 the other, 0 a flank. A robot within about 63° of the axis, seen
    from ``centre`` (its offset along the axis more than half its offset across), hides
    an end (at contact, 45° off the axis, a card still covers the end: anchored from the
    other end's card the insect was up to 16 mm off on the emulated rig); one farther
    round hides a flank.

    >>> [hidden_end(Fix(x, y, 0.0), (0.0, 0.0), 0.0) for x, y in ((60, 5), (-60, 0), (10, 60))]
    [1, -1, 0]
    """
    a = math.radians(axis_deg)
    ux, uy = math.cos(a), math.sin(a)
    along = (robot.x - centre[0]) * ux + (robot.y - centre[1]) * uy
    across = abs((robot.y - centre[1]) * ux - (robot.x - centre[0]) * uy)
    if abs(along) <= 0.5 * across:
        return 0
    return 1 if along > 0.0 else -1


def _touches(
    card: npt.NDArray[np.int32], xs: npt.NDArray[np.intp], ys: npt.NDArray[np.intp]
) -> bool:
    """Whether any of the pixels (xs, ys) lies in (or within a pixel of) the card polygon."""
    poly = card.reshape(-1, 1, 2).astype(np.float32)
    return any(
        cv2.pointPolygonTest(poly, (float(x), float(y)), True) >= -1.5
        for x, y in zip(xs, ys, strict=True)
    )


def outline_extent(
    points: npt.ArrayLike, centre: tuple[float, float], heading_deg: float
) -> tuple[float, float]:
    """How far the outline ``points`` reaches behind and ahead of ``centre`` along
    ``heading_deg`` (mm, both positive for an outline round its centre).

    >>> outline_extent([[-7.0, 0.0], [5.0, 4.0], [25.0, 0.0]], (5.0, 0.0), 0.0)
    (12.0, 20.0)
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    a = math.radians(heading_deg)
    along = (p[:, 0] - centre[0]) * math.cos(a) + (p[:, 1] - centre[1]) * math.sin(a)
    return -float(along.min()), float(along.max())


def resolve_front_back(
    axis_deg: float,
    jaws_deg: float | None,
    last_deg: float | None,
    motion_deg: float | None,
    *,
    disputed: int = 0,
    jaw_tolerance_deg: float = 50.0,
) -> tuple[float | None, int]:
    """Which end of the body axis ``axis_deg`` (known up to 180°) is the head; None if untold.

    The jaws (the contour's heading) say it when they lie within ``jaw_tolerance_deg``
    of one end; the last heading says the end nearer it (a beetle does not turn round
    between two frames unseen). When both speak and differ, the last heading wins once
    (``disputed`` counts the frames so far): a second frame in a row of the jaws
    disagreeing means the beetle did turn, and the jaws win. With neither, the end
    nearer the motion's direction (beetles walk forward), else None: ambiguous,
    reported as such. Returns the heading and the new dispute count.

    >>> resolve_front_back(10.0, 185.0, None, None)
    (190.0, 0)
    >>> resolve_front_back(10.0, None, 170.0, None)
    (190.0, 0)
    >>> resolve_front_back(10.0, 185.0, 20.0, None), resolve_front_back(10.0, 185.0, 20.0, None, disputed=1)
    ((10.0, 1), (190.0, 0))
    >>> resolve_front_back(10.0, 100.0, None, None)
    (None, 0)
    """
    ends = (axis_deg % 360.0, (axis_deg + 180.0) % 360.0)

    def nearer(ref: float) -> tuple[float, float]:
        d = [angle_between(e, ref) for e in ends]
        return (ends[0], d[0]) if d[0] <= d[1] else (ends[1], d[1])

    jaw_end = None
    if jaws_deg is not None:
        end, off = nearer(jaws_deg)
        jaw_end = end if off <= jaw_tolerance_deg else None
    last_end = None if last_deg is None else nearer(last_deg)[0]
    if jaw_end is not None and last_end is not None and jaw_end != last_end:
        return (jaw_end, 0) if disputed + 1 >= 2 else (last_end, disputed + 1)
    if jaw_end is not None:
        return jaw_end, 0
    if last_end is not None:
        return last_end, 0
    if motion_deg is not None:
        return nearer(motion_deg)[0], 0
    return None, 0


def axis_skew(
    third: tuple[float, float, float, float], second: tuple[float, float, float], theta: float
) -> float:
    """A shape's skewness along the direction ``theta`` (radians): μ₃ / μ₂^{3/2}.

    ``third`` = (μ30, μ21, μ12, μ03), ``second`` = (μ20, μ02, μ11), central moments
    divided by the mass (cv2's ``mu`` over ``m00``);
    μ₃ = c³μ30 + 3c²s μ21 + 3cs² μ12 + s³μ03 and μ₂ = c²μ20 + 2cs μ11 + s²μ02 (c = cos θ,
    s = sin θ) are the moments of the shape's projection on the direction. Positive: its
    long thin end lies ahead along ``theta``; scale-free (pixels or mm alike).

    >>> axis_skew((1.0, 0.0, 0.0, 0.0), (1.0, 1.0, 0.0), 0.0)
    1.0
    >>> axis_skew((1.0, 0.0, 0.0, 0.0), (1.0, 1.0, 0.0), math.pi)
    -1.0
    """
    mu30, mu21, mu12, mu03 = third
    mu20, mu02, mu11 = second
    c, s = math.cos(theta), math.sin(theta)
    m3 = c**3 * mu30 + 3 * c * c * s * mu21 + 3 * c * s * s * mu12 + s**3 * mu03
    m2 = c * c * mu20 + 2 * c * s * mu11 + s * s * mu02
    return m3 / m2**1.5 if m2 > 0.0 else 0.0


def axis_deg(mu20: float, mu02: float, mu11: float) -> float:
    """The principal axis' direction in [0, 180) of a shape's central second moments.

    θ = ½·atan2(2μ11, μ20 − μ02): the direction of largest spread.

    >>> axis_deg(4.0, 1.0, 0.0), axis_deg(1.0, 4.0, 0.0), axis_deg(2.0, 2.0, 1.0)
    (0.0, 90.0, 45.0)
    """
    return math.degrees(0.5 * math.atan2(2.0 * mu11, mu20 - mu02)) % 180.0


def pick_blob(
    dark: npt.NDArray[np.uint8],
    expected_px2: float,
    area_range: tuple[float, float],
    where: str,
) -> tuple[npt.NDArray[np.int32], float] | Lost:
    """The largest outer blob of the mask ``dark`` and its area, if it has an insect's size
    (``area_range`` × ``expected_px2``) and no second blob half its size competes; else
    :class:`Lost` saying why. The overhead tracker's and the on-board camera's
    (:mod:`briq.hw.onboard`) one rule."""
    contours, _ = cv2.findContours(dark, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return Lost(f"no dark blob {where}")
    areas = [cv2.contourArea(c) for c in contours]
    order = np.argsort(areas)[::-1]
    big = contours[int(order[0])]
    area = areas[int(order[0])]
    lo, hi = area_range
    if area < lo * expected_px2:
        return Lost(
            f"the largest dark blob is too small ({area:.0f} px², the insect's {expected_px2:.0f})"
        )
    if area > hi * expected_px2:
        return Lost(
            f"the largest dark blob is too large ({area:.0f} px², the insect's {expected_px2:.0f})"
        )
    if len(order) > 1 and areas[int(order[1])] > 0.5 * area:
        return Lost("two dark blobs of an insect's size")
    return big, float(area)


def darkness_moments(
    frame: npt.NDArray[np.uint8],
    blob: npt.NDArray[np.int32],
    exclude: npt.NDArray[np.uint8] | None = None,
) -> tuple[dict[str, float], int, int] | None:
    """The moments of the blob's darkness (the local background's grey less each pixel's,
    over the blob dilated by 2 px) in its region of interest, and that region's offset
    (x0, y0) in the frame; pixels of ``exclude`` (a robot's card) count as no part of it.
    A symmetric blur keeps the first and second moments of darkness, so the centroid and
    the axis are the silhouette's, not the threshold's (which loses thin jaws)."""
    height, width = frame.shape[:2]
    bx, by, bw, bh = cv2.boundingRect(blob)
    pad = 4
    x0, y0 = max(0, bx - pad), max(0, by - pad)
    x1, y1 = min(width, bx + bw + pad), min(height, by + bh + pad)
    roi = frame[y0:y1, x0:x1].astype(np.float32)
    mask = np.zeros(roi.shape, np.uint8)
    cv2.drawContours(mask, [blob], -1, 255, -1, offset=(-x0, -y0))
    mask = cv2.dilate(mask, np.ones((5, 5), np.uint8))
    if exclude is not None:
        mask[exclude[y0:y1, x0:x1] > 0] = 0
    outside = roi[mask == 0]
    if outside.size == 0:
        return None
    bg = float(np.median(outside))
    dark = np.clip(bg - roi, 0.0, None) * (mask > 0)
    m = cv2.moments(dark)
    if m["m00"] <= 0.0:
        return None
    return m, x0, y0


class Tracker:
    """The detector of one calibrated camera (module docstring); :meth:`track` is per frame."""

    def __init__(
        self,
        calib: Calibration,
        layout: Layout = LAYOUT,
        params: TrackerParams | None = None,
        k1: float = 0.0,
    ) -> None:
        self.calib, self.layout, self.k1 = calib, layout, k1
        self.params = TrackerParams() if params is None else params
        self.to_mm = calib.matrix()
        self.to_px = np.linalg.inv(self.to_mm)
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, layout.dictionary))
        dp = cv2.aruco.DetectorParameters()
        dp.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        # small markers (about 4 px a cell at 1024 × 768): read each cell from a 10-px
        # sample, away from its blurred edges, and correct all the bits the dictionary can
        # (a misread id is refused below: only the layout's ids count)
        dp.perspectiveRemovePixelPerCell = 10
        dp.perspectiveRemoveIgnoredMarginPerCell = 0.3
        dp.errorCorrectionRate = 1.0
        self.detector = cv2.aruco.ArucoDetector(dictionary, dp)
        w, h = calib.size_mm
        self.width, self.height = calib.image_size
        corners = self._px(np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]]))
        mask = np.zeros((self.height, self.width), np.uint8)
        cv2.fillPoly(mask, [np.round(corners).astype(np.int32)], 255)
        self.platform = cv2.erode(mask, np.ones((7, 7), np.uint8))  # its edge, blurred, is dark
        self.platform.flags.writeable = False
        ys, xs = np.nonzero(self.platform[::8, ::8])
        self.samples = (ys * 8, xs * 8)
        px_per_mm = math.sqrt(abs(np.linalg.det(self.to_px[:2, :2]))) if self.to_px[2, 2] else 1.0
        self.px_per_mm = px_per_mm / abs(self.to_px[2, 2])
        self.insect_px2 = silhouette_area_mm2() * self.px_per_mm**2

    def _px(self, pts_mm: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Arena points (n, 2) in the (distorted) image."""
        p = apply_homography(self.to_px, pts_mm)
        if self.k1 == 0.0:
            return p
        # forward distortion: the fixed point of undistort (three steps of iteration)
        d = p.copy()
        for _ in range(5):
            d = d + (p - undistort(d, self.width, self.height, self.k1))
        return d

    def _mm(self, pts_px: npt.ArrayLike) -> npt.NDArray[np.float64]:
        return apply_homography(self.to_mm, undistort(pts_px, self.width, self.height, self.k1))

    def markers(self, frame: npt.NDArray[np.uint8]) -> dict[int, npt.NDArray[np.float64]]:
        """Every marker found: id → its corners (4, 2) in pixels, ArUco's order."""
        corners, ids, _ = self.detector.detectMarkers(frame)
        if ids is None:
            return {}
        out: dict[int, npt.NDArray[np.float64]] = {}
        for c, i in zip(corners, ids.ravel().tolist(), strict=True):
            if i in out:  # the same id twice: neither is trusted
                out[i] = np.full((4, 2), np.nan)
            else:
                out[i] = np.asarray(c, dtype=np.float64).reshape(4, 2)
        return out

    def track(
        self, frame: npt.NDArray[np.uint8], t: float, memory: Memory
    ) -> tuple[Sighting, Memory]:
        """One frame's :class:`Sighting` at time ``t``, and the memory for the next frame."""
        lay, pp = self.layout, self.params
        n_robots = len(lay.robot_ids)
        if frame.shape != (self.height, self.width):
            why = Lost(
                f"frame of shape {frame.shape}, the calibration's is {(self.height, self.width)}"
            )
            return Sighting(t, why, (why,) * n_robots), memory
        if float(np.median(frame[self.samples])) < pp.min_platform_grey:
            why = Lost("no platform in view")
            return Sighting(t, why, (why,) * n_robots), memory
        found = self._robot_markers(frame, t, memory)
        robots: list[Seen] = []
        for rid in lay.robot_ids:
            c = found.get(rid)
            if c is None:
                robots.append(Lost("marker not found"))
                continue
            if not np.isfinite(c).all():
                robots.append(Lost(f"marker {rid} seen twice"))
                continue
            mm = self._mm(c)
            side = float(np.mean(np.hypot(*(mm - np.roll(mm, 1, axis=0)).T)))
            if abs(side / lay.robot_mm - 1.0) > pp.size_tolerance:
                robots.append(
                    Lost(f"marker {rid} of the wrong size ({side:.0f} mm, not {lay.robot_mm:g})")
                )
                continue
            x, y, h = pose_from_corners(mm)
            robots.append(Fix(x, y, h))
        insect, disputed, extent = self._insect(frame, t, robots, memory)
        new = memory
        if isinstance(insect, Fix) and insect.heading is not None:
            new = replace(memory, insect=insect, t=t, disputed=disputed, extent=extent)
        if any(isinstance(r, Fix) for r in robots):
            n = len(robots)
            olds = [*new.robots, *([None] * n)][:n]
            old_t = [*new.robots_t, *([-math.inf] * n)][:n]
            kept = tuple(r if isinstance(r, Fix) else olds[k] for k, r in enumerate(robots))
            times = tuple(t if isinstance(r, Fix) else old_t[k] for k, r in enumerate(robots))
            new = replace(new, robots=kept, robots_t=times)
        return Sighting(t, insect, tuple(robots)), new

    def _robot_markers(
        self, frame: npt.NDArray[np.uint8], t: float, memory: Memory
    ) -> dict[int, npt.NDArray[np.float64]]:
        """The robots' markers: each searched first in a window around its last fix (if it
        is recent), the whole frame searched only for those not found there."""
        lay, pp = self.layout, self.params
        found: dict[int, npt.NDArray[np.float64]] = {}
        half = round(pp.window_mm * self.px_per_mm)
        for k, rid in enumerate(lay.robot_ids):
            last = memory.robots[k] if k < len(memory.robots) else None
            if last is None or t - memory.robots_t[k] > pp.memory_s:
                continue
            ((u, v),) = self._px([[last.x, last.y]])
            x0, y0 = max(0, round(u) - half), max(0, round(v) - half)
            x1, y1 = min(self.width, round(u) + half), min(self.height, round(v) + half)
            if x1 - x0 < 16 or y1 - y0 < 16:
                continue
            got = self.markers(np.ascontiguousarray(frame[y0:y1, x0:x1]))
            if rid in got:
                found[rid] = got[rid] + np.array([x0, y0], dtype=np.float64)
        if any(rid not in found for rid in lay.robot_ids):
            for rid, c in self.markers(frame).items():
                found.setdefault(rid, c)
        return found

    def _insect(
        self, frame: npt.NDArray[np.uint8], t: float, robots: list[Seen], memory: Memory
    ) -> tuple[Seen, int, tuple[float, float] | None]:
        """The insect's sighting, the new dispute count and its outline's extent (the
        memory's: measured when it is wholly in view, kept otherwise)."""
        pp, lay = self.params, self.layout
        _, dark = cv2.threshold(frame, pp.dark_grey, 255, cv2.THRESH_BINARY_INV)
        dark = cv2.bitwise_and(dark, self.platform)
        cards = np.zeros_like(dark)
        side = lay.card_mm + 2.0 * pp.card_margin_mm
        polygons: list[tuple[Fix, npt.NDArray[np.int32]]] = []  # each robot's card, pixels
        for r in robots:
            if isinstance(r, Fix) and r.heading is not None:
                card = np.round(self._px(square(r.x, r.y, side, r.heading))).astype(np.int32)
                cv2.fillConvexPoly(cards, card, 255)
                polygons.append((r, card))
        if cards.any():
            dark = cv2.bitwise_and(dark, cv2.bitwise_not(cards))
        picked = pick_blob(dark, self.insect_px2, pp.area_range, "on the platform")
        if isinstance(picked, Lost):
            return picked, 0, memory.extent
        big, area = picked
        last = memory.insect
        recent = last is not None and t - memory.t <= pp.memory_s
        # a blob against a robot's card with its extent known is placed by its end in view
        anchor = recent and memory.extent is not None
        outline = self._mm(big.reshape(-1, 2))
        touched: list[Fix] = []  # the robots whose cards the blob touches
        if cards.any():
            bx, by, bw, bh = cv2.boundingRect(big)
            ox, oy = max(0, bx - 2), max(0, by - 2)
            ring = cards[oy : by + bh + 2, ox : bx + bw + 2]
            if ring.any():
                blob = np.zeros_like(ring)
                cv2.drawContours(blob, [big], -1, 255, -1, offset=(-ox, -oy))
                touches = cv2.bitwise_and(cv2.dilate(blob, np.ones((5, 5), np.uint8)), ring)
                if touches.any():
                    if area < pp.partial_area * self.insect_px2 and not anchor:
                        why = "the insect is against a robot (maybe under it)"
                        return Lost(why), 0, memory.extent
                    ys, xs = np.nonzero(touches)
                    touched = [r for r, card in polygons if _touches(card, xs + ox, ys + oy)]
                    if not touched:  # (rounding at a card's edge) the card nearest the blob
                        cx, cy = outline.mean(axis=0)
                        touched = [min((r for r, _ in polygons),
                                       key=lambda r: math.hypot(r.x - cx, r.y - cy))]  # fmt: skip
        got = darkness_moments(frame, big, cards)
        if got is None:
            return Lost("a degenerate blob"), 0, memory.extent
        m, x0, y0 = got
        cu, cv_ = x0 + m["m10"] / m["m00"], y0 + m["m01"] / m["m00"]
        th = math.radians(axis_deg(m["mu20"], m["mu02"], m["mu11"]))
        c, s = math.cos(th), math.sin(th)
        (x, y), (ax, ay) = self._mm([[cu, cv_], [cu + 5.0 * c, cv_ + 5.0 * s]])
        axis = math.degrees(math.atan2(ay - y, ax - x)) % 360.0
        ends = [hidden_end(r, (x, y), axis) for r in touched]
        if 1 in ends and -1 in ends:
            return Lost("the insect is between two robots (both its ends hidden)"), 0, memory.extent
        # the card over an end places the blob; over its flanks only, the nearer one
        at_end = [r for r, e in zip(touched, ends, strict=True) if e] or touched
        against = min(at_end, key=lambda r: math.hypot(r.x - x, r.y - y), default=None)
        # The head's end: the darkness' skew along the axis (the jaws and head are a long
        # thin end, the abdomen a heavy one) when it is clear, else the jaws that stick out
        # of the outline. The skew comes first: on axis-aligned poses the outline's
        # farthest points misread the head on 4.8 % of frames (the jaws, 2 px wide, fall
        # apart on the pixel grid), the skew on none (docs/hardware.md).
        jaws: float | None = None
        # (against a card with a recent heading the jaws may be under it: that heading decides)
        if against is None or not recent:
            n = m["m00"]
            third = (m["mu30"] / n, m["mu21"] / n, m["mu12"] / n, m["mu03"] / n)
            skew = axis_skew(third, (m["mu20"] / n, m["mu02"] / n, m["mu11"] / n), th)
            if abs(skew) >= pp.min_skew:
                # the skew is along th in the image; the axis in the arena is its image
                jaws = axis if skew > 0 else (axis + 180.0) % 360.0
            else:
                try:
                    jaws = heading_from_contour(outline)
                except ContourError:
                    jaws = None
        last_h = last.heading if recent and last is not None else None
        motion = None
        if recent and last is not None and math.hypot(x - last.x, y - last.y) >= pp.motion_mm:
            motion = math.degrees(math.atan2(y - last.y, x - last.x)) % 360.0
        heading, disputed = resolve_front_back(
            axis,
            jaws,
            last_h,
            motion,
            disputed=memory.disputed,
            jaw_tolerance_deg=pp.jaw_tolerance_deg,
        )
        extent = memory.extent
        if heading is not None and against is not None and extent is not None and anchor:
            x, y = anchored_centre(outline, (x, y), heading, (against.x, against.y), extent)
        elif heading is not None and against is None and area >= pp.partial_area * self.insect_px2:
            # wholly in view (off every card, not clipped: the blurred blob is 1.1-1.25
            # times the silhouette's area): its reach, measured
            extent = outline_extent(outline, (x, y), heading)
        return Fix(float(x), float(y), heading), disputed, extent


def detect_markers(
    frame: npt.NDArray[np.uint8], layout: Layout = LAYOUT
) -> dict[int, npt.NDArray[np.float64]]:
    """Every marker of ``layout``'s dictionary in ``frame``: id → corners (4, 2) in pixels."""
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, layout.dictionary))
    dp = cv2.aruco.DetectorParameters()
    dp.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    dp.perspectiveRemovePixelPerCell = 10
    dp.perspectiveRemoveIgnoredMarginPerCell = 0.3
    corners, ids, _ = cv2.aruco.ArucoDetector(dictionary, dp).detectMarkers(frame)
    if ids is None:
        return {}
    return {
        int(i): np.asarray(c, dtype=np.float64).reshape(4, 2)
        for c, i in zip(corners, ids.ravel().tolist(), strict=True)
    }


def calibrate(
    frame: npt.NDArray[np.uint8],
    arena: str,
    size_mm: tuple[float, float],
    layout: Layout = LAYOUT,
    k1: float = 0.0,
) -> Calibration:
    """The platform's :class:`Calibration` from one frame showing the four corner markers.

    The 16 corners of the corner markers (their places: :func:`briq.hw.layout.corner_points`)
    fix the image-to-arena homography (:func:`briq.hw.homography.fit_homography`); its
    fit's root-mean-square error, in pixels, is kept beside it. A missing corner marker is
    a :class:`~briq.hw.homography.CalibrationError` naming it.
    """
    h, w = frame.shape[:2]
    found = detect_markers(frame, layout)
    where = corner_points(size_mm, layout)
    missing = [i for i in layout.corner_ids if i not in found]
    if missing:
        raise CalibrationError(
            f"corner marker(s) {', '.join(map(str, missing))} not found in the frame "
            f"(found {sorted(found) or 'none'}): the four corners must be in view"
        )
    px = undistort(np.vstack([found[i] for i in layout.corner_ids]), w, h, k1)
    mm = np.vstack([where[i] for i in layout.corner_ids])
    to_mm = fit_homography(px, mm)
    back = apply_homography(np.linalg.inv(to_mm), mm)
    rms = float(np.sqrt(np.mean(np.sum((back - px) ** 2, axis=1))))
    m = (to_mm / to_mm[2, 2]).ravel().tolist()
    return Calibration(
        (m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]), (w, h), arena, size_mm, 4, rms
    )
