"""Per-frame object discovery: RGB frame + camera + head angles -> spatio-temporally coherent object candidates.

Steps (thesis App. B, Fig. B.1, with the additions listed in `DiscoveryParams`), for each segmentation level:
resize to the level's resolution -> Felzenszwalb segmentation -> per-segment sums and adjacency -> merging of
slivers (and optionally of similar neighbours) -> region adjacency graph with attributes as viewing directions ->
graph matching against the level's window (and re-identification of lost tracks) -> temporal coherence (the
steadiness rule, or the thesis's lifespan count). Coherent segments of every level are the candidates, less the
small ones, those of a level that must agree with another and does not, and those that duplicate a candidate of an
earlier level.

FrameResult.timings (ms): resize, segment (Felzenszwalb), rag (sums and adjacency), merge (merging and the graph's
attributes), track (matching and coherence), dedup (across levels and building the outputs), total.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field, fields

import cv2
import numpy as np

from apes_common.geometry import PinholeCamera
from attentive_robot.discovery.rag import (
    PixelGrid,
    RegionGraph,
    RegionStats,
    assemble,
    edge_strengths,
    merge_similar,
    merge_slivers,
    merge_stats,
    region_stats,
)
from attentive_robot.discovery.segmentation import (
    SHADOW_WIDTH_FRAC,
    GraphSegmenter,
    fill_shadows,
    split_at_range_jumps,
)
from attentive_robot.discovery.steadiness import NodeViews, TrackSteadiness
from attentive_robot.discovery.tracking import LOCK_MODES, SegmentTracker

# A candidate nested this much or more in another level's larger one is the same region at a finer level.
NESTED_MAX_SHARE = 0.95


@dataclass
class DiscoveryParams:
    """Object-discovery parameters: the shipped setting, thesis values where the thesis gives one (`thesis()`: the
    literal thesis method). The other values were chosen on the simulated scenes' sweeps (`./apes eval discovery`)
    and on real footage.

    The thesis's method (App. B):
    seg_sigma, seg_k, seg_min_size: Felzenszwalb's sigma, k and minimum segment size (px) at the 640x480 reference;
        the minimum size is scaled by area to each level's resolution.
    working_width, working_height: the resolution level 0 is segmented at. Segmentation is the costliest step, and
        256x192 still resolves an object of seg_min_size px at 640x480.
    seg_k_working: k at the working resolution (None: seg_k). A smaller image merges otherwise (see segmentation.py);
        600 gives object-sized segments at 256x192.
    sig_weights: position, area, colour and edge weights of the signature distance (eq. B.1) on normalised
        attributes (tracking.py defines the normalisation).
    seg_match_threshold: the largest signature distance of a valid match (tau_s as a match cost). 0.5 lets a segment
        entering the view grow by half its solid angle between frames and keeps unlike neighbours apart.
    track_window: how many previous region graphs an unmatched segment is tried against (tau_w).
    coherence_lifespan: the lifespan (frames observed) at which a segment becomes an object candidate (tau_s), with
        the steadiness rule off.
    position_scale_deg: position normalisation of the signature; None: the camera's horizontal field of view.

    Beyond the thesis:
    extra_levels: further segmentation levels, each (width, height, k, min_size at the 640x480 reference), segmented
        from the working image and tracked on its own; their candidates count unless they duplicate one of an earlier
        level. One Felzenszwalb setting cannot keep shaded walls and sofas whole (the coarse level, k 600) and part
        wooden furniture from a wooden floor (the fine one, k 200) at once. () disables them.
    dedup_iou: a candidate of a later level whose IoU with a candidate of an earlier level exceeds this is dropped.
    merge_sliver_ratio: segments with fewer pixels per boundary pixel than this (one-pixel rims along strong edges,
        left by smoothing and resizing) are merged into their most similar neighbour; 0 disables.
    merge_delta_e, merge_max_edge: adjacent segments whose mean CIELAB colours differ by less than merge_delta_e
        (CIE76) and whose shared boundary is weaker than merge_max_edge (mean grey-level gradient per pixel) are
        merged. Off (0): it merged more distinct objects than it reunited.
    min_candidate_frac: segments covering less than this share of the image are tracked but not reported (few such
        small ones are objects); 0 disables.
    reid_distance, reid_colour: a node left unmatched by both assignments takes over a track lost within the window
        when the centroids are at most reid_distance equivalent-disk radii (of the larger) apart and the mean colours
        differ by at most reid_colour (mean normalised CIELAB), whatever the sizes: on real footage most new tracks
        at a lost track's place are the same surface split or merged with a neighbour. 0 disables.
    steady_max_area_change, steady_max_position_change, steady_alpha: the steadiness rule (steadiness.TrackSteadiness):
        running means (weight steady_alpha for the newest) of a track's relative size change and of its centroid
        jump on the sphere in angular radii must stay within these limits for it to become a candidate, which holds
        back the flickering segments of real footage; once reported it stays one while tracked, so candidates do not
        blink. steady_max_area_change 0 disables the rule (coherence_lifespan alone, as in the thesis).
    steady_max_edge_change: while the head turns, a border segment is measured by the box edges away from the borders
        it touches: the running mean of their jump on the sphere, in radii less one working pixel, must stay within
        this limit (0: border segments are excused while the head turns). 0.6 is the tightest limit that keeps the
        sweeps' recall: a simulated surface's far edge moves too, as its hidden part comes into view.
    steady_lifespan: with the rule on, the lifespan at which a steady track becomes a candidate (in place of
        coherence_lifespan): a track measured steady once is as good as one counted five times, and objects
        entering the view are found sooner.
    track_partial_max_turn: while the head pans (turns between two frames by less than this share of the horizontal
        field of view; 0: sizes always compared), the trackers do not compare the size of a segment cut by the image
        border (Signatures.partial), so a surface that leaves the view and comes back in part keeps its track. Over a
        saccade the view changes too much for position and colour alone.
    track_lock_mutual: "off", "partial" or "all": each tracking assignment first fixes the pairs of a segment and a
        track that are each other's cheapest match ("partial": only where one of them is cut by the border while the
        head pans), then assigns the rest for the most matches (tracking.gated_assignment). "off" (the thesis): the
        most matches first. The others keep ids on their objects better, but the place model, tuned with "off",
        falls below its targets with them.
    track_drift_min_matches: the trackers move the previous frames' segments by the common motion of the view before
        matching (SegmentTracker.drift: the median shift on the sphere of the last frame's matches, at least this
        many, where it stands out of their spread and the frame before agrees; 0: off). A static room keeps its
        directions, so on the robot it is about 0; it keeps like neighbours on their tracks where the whole view
        moves on the sphere (head angles late or wrong while the head turns). 5: the fewest shifts whose median means
        something.
    still_min_age_s: while the head is still (turned by less than one working pixel since the last frame), a steady
        track becomes a candidate only once it was first seen at least this long ago (s, by the frames' stamps; no
        stamp: no rule); a reported track stays one. 0 disables. A still head gives every object in view the time it
        needs; 0.4 s is the thesis's tau_s of 5 frames at 10 Hz, within the gaze loop's 0.5 s dwell, at any frame
        rate.
    sprawl_max_fill, sprawl_min_gradient, sprawl_max_frac: a region under sprawl_max_frac of the image (0: any size)
        that fills less than sprawl_max_fill of its bounding box and whose mean grey-level gradient exceeds
        sprawl_min_gradient (grey levels per pixel) is tracked but not reported (`sprawling`): a union of pieces of
        several things, or the gaps of a textured surface. Off (sprawl_max_fill 0): with it the place model falls
        below its targets.
    range_jump: with a registered depth image (`process(..., depth=)`), every level's segments are cut where the
        range between neighbouring pixels jumps by more than this share of the nearer one
        (segmentation.split_at_range_jumps): colour cannot part touching things of one colour, their ranges can. 0:
        off; without depth it does nothing. 0.1 from the geometry, not tuned: a floor 5 m away changes its range by
        about 2 % a working pixel.
    nested_min_share: a candidate of which at least this share, and less than NESTED_MAX_SHARE, lies inside a larger
        candidate of another level is not reported (0: off). Where two levels disagree on a boundary, the smaller
        candidate holds a part of the larger one and part of its surroundings, and seldom an object.
    agreement_levels, agreement_iou: candidates of these levels must overlap a region (candidate or not) of another
        level by IoU > agreement_iou. (2,): the fine level's candidates alone are seldom objects. Missing levels are
        ignored.
    """

    seg_sigma: float = 0.7
    seg_k: float = 150.0
    seg_min_size: int = 1000
    working_width: int = 256
    working_height: int = 192
    seg_k_working: float | None = 600.0
    sig_weights: tuple[float, float, float, float] = (0.8, 0.7, 0.5, 0.0)
    seg_match_threshold: float = 0.5
    track_window: int = 10
    coherence_lifespan: int = 5
    position_scale_deg: float | None = None
    extra_levels: tuple[tuple[int, int, float, int], ...] = ((128, 96, 600.0, 2000), (128, 96, 200.0, 1000))
    dedup_iou: float = 0.7
    merge_sliver_ratio: float = 1.6
    merge_delta_e: float = 0.0
    merge_max_edge: float = 12.0
    min_candidate_frac: float = 0.0075
    reid_distance: float = 1.0
    reid_colour: float = 0.05
    steady_max_area_change: float = 0.05
    steady_max_position_change: float = 0.1
    steady_alpha: float = 0.15
    steady_lifespan: int = 2
    steady_max_edge_change: float = 0.6
    track_partial_max_turn: float = 0.1
    track_lock_mutual: str = "off"
    track_drift_min_matches: int = 5
    still_min_age_s: float = 0.4
    sprawl_max_fill: float = 0.0
    sprawl_min_gradient: float = 12.0
    sprawl_max_frac: float = 0.0
    agreement_levels: tuple[int, ...] = (2,)
    agreement_iou: float = 0.5
    range_jump: float = 0.1
    nested_min_share: float = 0.5

    def __post_init__(self):
        self.sig_weights = tuple(float(w) for w in self.sig_weights)
        if len(self.sig_weights) != 4 or any(not w >= 0 for w in self.sig_weights):
            raise ValueError(f"sig_weights must be 4 non-negative numbers, got {self.sig_weights}")
        if self.track_window < 1 or self.coherence_lifespan < 1:
            raise ValueError(
                f"track_window ({self.track_window}) and coherence_lifespan ({self.coherence_lifespan}) must be >= 1"
            )
        if not self.seg_match_threshold > 0 or not (self.position_scale_deg is None or self.position_scale_deg > 0):
            raise ValueError("seg_match_threshold and position_scale_deg (when set) must be positive")
        if not (self.reid_distance >= 0 and self.reid_colour >= 0):
            raise ValueError("reid_distance (0: off) and reid_colour must be >= 0")
        if not (self.steady_max_position_change > 0 and 0 < self.steady_alpha <= 1):
            raise ValueError("steady_max_position_change must be > 0 and steady_alpha in (0, 1]")
        levels = []
        for lv in self.extra_levels:  # ROS parameters arrive as lists
            if len(lv) != 4:
                raise ValueError(f"an extra level is (width, height, k, min_size), got {lv}")
            w, h, k, m = int(lv[0]), int(lv[1]), float(lv[2]), int(lv[3])
            if w <= 0 or h <= 0 or k <= 0 or m < 1:
                raise ValueError(f"invalid extra level {lv}")
            levels.append((w, h, k, m))
        self.extra_levels = tuple(levels)
        self.agreement_levels = tuple(int(i) for i in self.agreement_levels)
        if any(i < 0 for i in self.agreement_levels):
            raise ValueError(f"agreement_levels must be level indices >= 0, got {self.agreement_levels}")
        if self.steady_max_area_change < 0 or self.steady_lifespan < 1 or not self.still_min_age_s >= 0:
            raise ValueError("steady_max_area_change must be >= 0 (0: off), steady_lifespan >= 1, still_min_age_s >= 0")
        if isinstance(self.track_lock_mutual, bool):  # YAML 1.1 reads an unquoted off / on as a bool
            self.track_lock_mutual = "all" if self.track_lock_mutual else "off"
        if self.track_lock_mutual not in LOCK_MODES:
            raise ValueError(f"track_lock_mutual must be one of {LOCK_MODES}, got {self.track_lock_mutual!r}")
        self.track_drift_min_matches = int(self.track_drift_min_matches)
        if self.track_drift_min_matches < 0:
            raise ValueError(f"track_drift_min_matches must be >= 0 (0: off), got {self.track_drift_min_matches}")
        if not self.range_jump >= 0:
            raise ValueError(f"range_jump must be >= 0 (0: off), got {self.range_jump}")
        if not 0 <= self.nested_min_share < NESTED_MAX_SHARE:
            raise ValueError(
                f"nested_min_share must be in [0, {NESTED_MAX_SHARE}) (0: off), got {self.nested_min_share}"
            )
        if not self.sprawl_max_frac >= 0:
            raise ValueError(f"sprawl_max_frac must be >= 0 (0: any size), got {self.sprawl_max_frac}")
        if not (self.steady_max_edge_change >= 0 and self.track_partial_max_turn >= 0):
            raise ValueError("steady_max_edge_change and track_partial_max_turn must be >= 0 (0: off)")

    @classmethod
    def thesis(cls, width: int = 640, height: int = 480) -> DiscoveryParams:
        """The literal thesis method: one segmentation at full resolution with the thesis k, no additions."""
        return cls(
            working_width=width,
            working_height=height,
            seg_k_working=None,
            extra_levels=(),
            merge_sliver_ratio=0.0,
            merge_delta_e=0.0,
            min_candidate_frac=0.0,
            reid_distance=0.0,
            track_lock_mutual="off",
            track_drift_min_matches=0,
            steady_max_area_change=0.0,
            agreement_levels=(),
            sprawl_max_fill=0.0,
            range_jump=0.0,
            nested_min_share=0.0,
        )

    @classmethod
    def from_dict(cls, values: dict) -> DiscoveryParams:
        """From a ROS parameter dict; unknown keys are an error naming the key."""
        known = {f.name for f in fields(cls)}
        for key in values:
            if key not in known:
                raise ValueError(f"unknown discovery parameter '{key}'")
        return cls(**values)


@dataclass
class Candidate:
    """A spatio-temporally coherent segment: an object candidate of one frame."""

    id: int
    pan: float  # rad, centroid direction
    tilt: float  # rad
    angular_radius: float  # rad, of the enclosing disk
    solid_angle: float  # sr
    area_px: int  # pixels at the input resolution
    mean_rgb: tuple[float, float, float]
    lifespan: int  # frames observed, >= coherence_lifespan
    bbox: tuple[int, int, int, int]  # (x, y, w, h) at the input resolution
    centroid_px: tuple[float, float]  # (u, v) at the input resolution
    label: int  # node label in `graph.labels`
    level: int  # 0: the working-resolution segmentation, 1...: params.extra_levels
    graph: RegionGraph = field(repr=False)

    def mask(self) -> np.ndarray:
        """Bool (H, W) mask at the input resolution."""
        return self.graph.mask(self.label)

    def crop(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The bbox crop of an input-resolution image and the candidate's mask within it."""
        x, y, w, h = self.bbox
        return rgb[y : y + h, x : x + w], self.mask()[y : y + h, x : x + w]


@dataclass
class Segment:
    """A segment of one frame that is not (yet) coherent, for debug images."""

    id: int
    pan: float
    tilt: float
    centroid_px: tuple[float, float]
    lifespan: int
    level: int


@dataclass
class LevelResult:
    """One segmentation level of a frame: its region graph and each node's track."""

    graph: RegionGraph
    track_ids: np.ndarray  # (n,) track of each node
    lifespans: np.ndarray  # (n,)
    reported: np.ndarray  # (n,) bool: the node is a candidate of this frame


@dataclass
class FrameResult:
    candidates: list[Candidate]
    segments: list[Segment]  # the non-coherent segments of this frame (all levels)
    timings: dict[str, float]  # ms per step
    levels: list[LevelResult]
    stamp: float | None = None
    head_pan: float = 0.0
    head_tilt: float = 0.0

    @property
    def graph(self) -> RegionGraph:
        """The working-resolution (level 0) region graph."""
        return self.levels[0].graph

    @property
    def track_ids(self) -> np.ndarray:
        return self.levels[0].track_ids

    @property
    def lifespans(self) -> np.ndarray:
        return self.levels[0].lifespans


class _Level:
    def __init__(
        self,
        index: int,
        segmenter: GraphSegmenter,
        tracker: SegmentTracker,
    ):
        self.index = index
        self.segmenter = segmenter
        self.tracker = tracker
        self.grid: PixelGrid | None = None

    def grid_for(self, camera: PinholeCamera) -> PixelGrid:
        w, h = self.segmenter.width, self.segmenter.height
        if self.grid is None or not self.grid.matches(camera, w, h):
            self.grid = PixelGrid(camera, w, h)
        return self.grid


def touches_border(labels: np.ndarray, n: int) -> np.ndarray:
    """(n,) bool: which labels 0..n-1 of a label image have a pixel on the image border."""
    return border_sides(labels, n).any(axis=1)


def border_sides(labels: np.ndarray, n: int) -> np.ndarray:
    """(n, 4) bool: which labels 0..n-1 of a label image touch its left, right, top and bottom border."""
    out = np.zeros((n, 4), bool)
    for k, line in enumerate((labels[:, 0], labels[:, -1], labels[0], labels[-1])):
        out[line, k] = True
    return out


def grey_gradient(rgb: np.ndarray) -> np.ndarray:
    """(h, w) float32 grey-level gradient magnitude, in grey levels per pixel (3x3 Sobel / 8)."""
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    return cv2.magnitude(cv2.Sobel(grey, cv2.CV_32F, 1, 0), cv2.Sobel(grey, cv2.CV_32F, 0, 1)) * 0.125


def sprawling(
    graph: RegionGraph, work: np.ndarray, max_fill: float, min_gradient: float, max_area_px: float = np.inf
) -> np.ndarray:
    """(n,) bool: regions that fill less than max_fill of their bounding box and whose mean grey-level gradient
    (over their pixels of the working image `work`) exceeds min_gradient: a union of pieces of several things.
    Only regions under max_area_px (input pixels) count."""
    box = graph.bbox[:, 2].astype(np.float64) * graph.bbox[:, 3]
    sparse = (graph.area_px < max_fill * np.maximum(box, 1.0)) & (graph.area_px < max_area_px)
    if not sparse.any():
        return sparse
    total = np.bincount(graph.labels.ravel(), weights=grey_gradient(work).ravel(), minlength=graph.n)
    mean = total / np.maximum(graph.sums[:, 3], 1.0)  # the working pixel count
    return sparse & (mean > min_gradient)


def level_intersection(a: RegionGraph, b: RegionGraph) -> np.ndarray:
    """(n_a, n_b) pixels shared by the regions of two levels, counted on the smaller level's pixel grid (the larger
    one's labels sampled at its pixel centres): approximate, and cheaper than at the larger resolution. Row and
    column sums are the regions' areas on that grid."""
    if a.labels.size < b.labels.size:
        return level_intersection(b, a).T
    fh, fw = a.labels.shape
    ch, cw = b.labels.shape
    rows = ((2 * np.arange(ch) + 1) * fh) // (2 * ch)
    cols = ((2 * np.arange(cw) + 1) * fw) // (2 * cw)
    a_down = a.labels[rows[:, None], cols[None, :]].astype(np.int64)
    na, nb = a.n, b.n
    return np.bincount((a_down * nb + b.labels).ravel(), minlength=na * nb).reshape(na, nb)


def level_overlap(a: RegionGraph, b: RegionGraph) -> np.ndarray:
    """(n_a, n_b) IoU of the regions of two levels (level_intersection's grid)."""
    table = level_intersection(a, b)
    return table / np.maximum(table.sum(axis=1)[:, None] + table.sum(axis=0)[None, :] - table, 1)


def partly_nested(tables: dict[tuple[int, int], np.ndarray], reported: list[np.ndarray], lo: float) -> list[np.ndarray]:
    """For each level, which of its reported regions have at least lo and less than NESTED_MAX_SHARE of their area
    inside a larger reported region of another level. tables[(a, b)], a < b: level_intersection of levels a and b;
    reported: each level's bool mask over its regions. All levels are judged against the same reported sets."""
    share = [np.zeros(r.size) for r in reported]
    for (a, b), table in tables.items():
        area_a, area_b = table.sum(axis=1), table.sum(axis=0)
        # of level b's regions inside level a's larger ones, and the other way round
        inside_b = np.where(area_a[:, None] > area_b[None, :], table, 0) / np.maximum(area_b, 1)[None, :]
        inside_a = np.where(area_b[None, :] > area_a[:, None], table, 0) / np.maximum(area_a, 1)[:, None]
        if reported[a].any():
            share[b] = np.maximum(share[b], inside_b[reported[a]].max(axis=0))
        if reported[b].any():
            share[a] = np.maximum(share[a], inside_a[:, reported[b]].max(axis=1))
    return [r & (s >= lo) & (s < NESTED_MAX_SHARE) for r, s in zip(reported, share, strict=True)]


def level_segmenters(p: DiscoveryParams) -> list[GraphSegmenter]:
    """The segmenter of each level: level 0 at the working resolution, then those of p.extra_levels."""
    k0 = p.seg_k if p.seg_k_working is None else p.seg_k_working
    level0 = GraphSegmenter(p.seg_sigma, k0, p.seg_min_size, p.working_width, p.working_height)
    return [level0, *(GraphSegmenter(p.seg_sigma, k, min_size, w, h) for w, h, k, min_size in p.extra_levels)]


class DiscoveryPipeline:
    """Stateful per-frame discovery. Not thread-safe: one instance per camera stream."""

    def __init__(self, params: DiscoveryParams | None = None, camera: PinholeCamera | None = None):
        self.params = params or DiscoveryParams()
        self.camera = camera or PinholeCamera.xtion()
        p = self.params
        ids = itertools.count()  # one source for every level's tracker: track ids are unique across levels
        # One steadiness for every level, for the same reason.
        self.steadiness = TrackSteadiness(p) if p.steady_max_area_change > 0 else None
        self.levels = [
            _Level(i, segmenter, SegmentTracker(p, self.camera, ids)) for i, segmenter in enumerate(level_segmenters(p))
        ]
        self._last_head: tuple[float, float] | None = None  # head angles of the previous frame

    @property
    def segmenter(self) -> GraphSegmenter:
        return self.levels[0].segmenter

    @property
    def tracker(self) -> SegmentTracker:
        return self.levels[0].tracker

    def reset(self) -> None:
        """Forget all tracks (e.g. after the base moved)."""
        for lv in self.levels:
            lv.tracker.reset()
        if self.steadiness is not None:
            self.steadiness.reset()
        self._last_head = None

    def segment(self, rgb: np.ndarray) -> list[np.ndarray]:
        """The label images of every level (the segmentation step alone, for benchmarks)."""
        base = self.levels[0].segmenter.resize(rgb)
        return [lv.segmenter.segment_working(lv.segmenter.resize(base)) for lv in self.levels]

    def process(
        self,
        rgb: np.ndarray,
        head_pan: float,
        head_tilt: float,
        stamp: float | None = None,
        depth: np.ndarray | None = None,
    ) -> FrameResult:
        """Discover candidates in one RGB (H, W, 3) uint8 frame seen at the head angles (rad) of its stamp.
        depth, optional: the registered range image (H, W) in metres (NaN, inf or 0: no return), for range_jump."""
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f"expected an (H, W, 3) uint8 RGB image, got {rgb.shape} {rgb.dtype}")
        if depth is not None and np.shape(depth) != rgb.shape[:2]:
            raise ValueError(f"depth image {np.shape(depth)} does not match the {rgb.shape[1]}x{rgb.shape[0]} image")
        if not (math.isfinite(head_pan) and math.isfinite(head_tilt)):
            raise ValueError(f"head angles must be finite, got pan={head_pan} tilt={head_tilt}")
        p = self.params
        camera = self.camera
        if (rgb.shape[1], rgb.shape[0]) != (camera.width, camera.height):
            # A CameraInfo at another binning: the same optics at this image size.
            camera = camera.scaled(rgb.shape[1], rgb.shape[0])
        timings = dict.fromkeys(("resize", "segment", "rag", "merge", "track", "dedup", "total"), 0.0)
        t_start = time.perf_counter()
        base = None
        results: list[LevelResult] = []
        coherent_levels: list[np.ndarray] = []  # before the size rule and the dedup, for the debug segments
        level_sides: list[np.ndarray] = []
        works: list[np.ndarray] = []  # each level's working image
        # A pan, not a saccade: the head turned since the last frame, by less than a share of the field of view.
        panning = None
        turn = (
            abs(head_pan - self._last_head[0]) + abs(head_tilt - self._last_head[1])
            if self._last_head is not None
            else 0.0
        )
        if p.track_partial_max_turn > 0:
            panning = 1e-6 < turn < p.track_partial_max_turn * camera.hfov
        # A still head gives every object in view all the time it needs: a track must have been seen for a while.
        still = stamp is not None and p.still_min_age_s > 0 and turn < camera.hfov / p.working_width
        for lv in self.levels:
            t0 = time.perf_counter()
            # Extra levels from the working image: cheap (mostly integer) factors.
            work = lv.segmenter.resize(rgb if base is None else base)
            base = work if base is None else base
            t1 = time.perf_counter()
            labels = lv.segmenter.segment_working(work)
            if depth is not None and p.range_jump > 0:
                h, w = labels.shape
                ranges = cv2.resize(np.asarray(depth, np.float32), (w, h), interpolation=cv2.INTER_NEAREST)
                ranges = fill_shadows(ranges, int(SHADOW_WIDTH_FRAC * w))
                labels = split_at_range_jumps(labels, ranges, p.range_jump)
            t2 = time.perf_counter()
            stats = region_stats(labels, work, lv.grid_for(camera))
            t3 = time.perf_counter()
            graph = assemble(self._merge(stats, work), head_pan, head_tilt)
            t4 = time.perf_counter()
            sides = border_sides(graph.labels, graph.n)
            partial = sides.any(axis=1) & panning if panning is not None else None
            ids, lifespans = lv.tracker.update(graph, partial)
            t5 = time.perf_counter()
            steps = (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4)
            for key, dt in zip(("resize", "segment", "rag", "merge", "track"), steps, strict=True):
                timings[key] += dt * 1e3
            results.append(LevelResult(graph, ids, lifespans, lv.tracker.coherent(lifespans)))
            level_sides.append(sides)
            works.append(work)
        t5 = time.perf_counter()
        if self.steadiness is not None:
            # Every level's nodes in one update (ids are unique across levels): a third of the cost of one per level.
            ids = np.concatenate([res.track_ids for res in results])
            sides = np.concatenate(level_sides)
            steady = self.steadiness.update(
                ids,
                NodeViews.concat([NodeViews.of(res.graph) for res in results]),
                sides.any(axis=1),
                (head_pan, head_tilt),
                set().union(*(lv.tracker.alive() for lv in self.levels)),
                sides,
                stamp,
            )
            steady &= np.concatenate([res.lifespans for res in results]) >= p.steady_lifespan
            if still:
                # Seen for still_min_age_s (1 ms of slack for float stamps); the reported ones stay candidates.
                steady &= (self.steadiness.ages(ids, stamp) >= p.still_min_age_s - 1e-3) | self.steadiness.confirmed(
                    ids
                )
            for res, part in zip(results, np.split(steady, np.cumsum([r.graph.n for r in results])[:-1]), strict=True):
                res.reported = part
        for res, work in zip(results, works, strict=True):
            coherent_levels.append(res.reported.copy())
            graph = res.graph
            if p.min_candidate_frac > 0:
                res.reported &= graph.area_px >= p.min_candidate_frac * camera.width * camera.height
            if p.sprawl_max_fill > 0 and res.reported.any():
                # Not held back by the hysteresis: most such regions were compact when they were reported.
                small = p.sprawl_max_frac * camera.width * camera.height if p.sprawl_max_frac > 0 else np.inf
                res.reported &= ~sprawling(graph, work, p.sprawl_max_fill, p.sprawl_min_gradient, small)
        self._last_head = (head_pan, head_tilt)
        t6 = time.perf_counter()
        timings["track"] += (t6 - t5) * 1e3
        overlaps: dict[tuple[int, int], np.ndarray] = {}

        def overlap(a: int, b: int) -> np.ndarray:
            if (a, b) not in overlaps:
                overlaps[(a, b)] = level_overlap(results[a].graph, results[b].graph)
            return overlaps[(a, b)]

        for b in p.agreement_levels:
            if b < len(results) and len(results) > 1 and results[b].reported.any():  # a missing level: no rule
                agree = np.zeros(results[b].graph.n, bool)
                for a in range(len(results)):
                    if a != b:
                        agree |= ((overlap(a, b) if a < b else overlap(b, a).T) > p.agreement_iou).any(axis=0)
                results[b].reported &= agree
        for b in range(1, len(results)):
            for a in range(b):
                if results[a].reported.any() and results[b].reported.any():
                    iou = overlap(a, b)[results[a].reported]
                    results[b].reported &= ~(iou > p.dedup_iou).any(axis=0)
        if p.nested_min_share > 0 and len(results) > 1:
            tables = {
                (a, b): level_intersection(results[a].graph, results[b].graph)
                for a in range(len(results))
                for b in range(a + 1, len(results))
            }
            nested = partly_nested(tables, [res.reported for res in results], p.nested_min_share)
            for res, drop in zip(results, nested, strict=True):
                res.reported &= ~drop
        if self.steadiness is not None:
            self.steadiness.confirm(np.concatenate([res.track_ids[res.reported] for res in results]))
        candidates: list[Candidate] = []
        segments: list[Segment] = []
        for lv, res, coherent in zip(self.levels, results, coherent_levels, strict=True):
            g = res.graph
            for j in range(g.n):
                cu, cv = float(g.centroid[j, 0]), float(g.centroid[j, 1])
                if res.reported[j]:
                    x, y, w, h = (int(v) for v in g.bbox[j])
                    r, gg, b = (float(v) for v in g.rgb[j])
                    candidates.append(
                        Candidate(
                            id=int(res.track_ids[j]),
                            pan=float(g.pan[j]),
                            tilt=float(g.tilt[j]),
                            angular_radius=float(g.angular_radius[j]),
                            solid_angle=float(g.solid_angle[j]),
                            area_px=int(g.area_px[j]),
                            mean_rgb=(r, gg, b),
                            lifespan=int(res.lifespans[j]),
                            bbox=(x, y, w, h),
                            centroid_px=(cu, cv),
                            label=j,
                            level=lv.index,
                            graph=g,
                        )
                    )
                elif not coherent[j]:
                    segments.append(
                        Segment(
                            int(res.track_ids[j]),
                            float(g.pan[j]),
                            float(g.tilt[j]),
                            (cu, cv),
                            int(res.lifespans[j]),
                            lv.index,
                        )
                    )
        t7 = time.perf_counter()
        timings["dedup"] = (t7 - t6) * 1e3
        timings["total"] = (t7 - t_start) * 1e3
        return FrameResult(candidates, segments, timings, results, stamp, head_pan, head_tilt)

    def _merge(self, stats: RegionStats, work: np.ndarray) -> RegionStats:
        p = self.params
        if stats.n > 1 and p.merge_sliver_ratio > 0:
            stats = merge_stats(stats, merge_slivers(stats, p.merge_sliver_ratio))
        if stats.n > 1 and p.merge_delta_e > 0:
            lut = merge_similar(stats, p.merge_delta_e, edge_strengths(stats, grey_gradient(work)), p.merge_max_edge)
            stats = merge_stats(stats, lut)
        return stats


def debug_image(rgb: np.ndarray, result: FrameResult, boundaries: bool = True) -> np.ndarray:
    """RGB copy of the frame with coherent candidates as green crosses and non-coherent segments as red crosses
    (thesis Fig. 2.4); segment boundaries in grey when asked."""
    out = np.ascontiguousarray(rgb.copy())
    if boundaries:
        lab_full = result.graph.label_image()
        edge = np.zeros(lab_full.shape, bool)
        edge[:, 1:] |= lab_full[:, 1:] != lab_full[:, :-1]
        edge[1:, :] |= lab_full[1:, :] != lab_full[:-1, :]
        out[edge] = (160, 160, 160)
    size = max(8, rgb.shape[1] // 40)
    for s in result.segments:
        cv2.drawMarker(
            out, (int(round(s.centroid_px[0])), int(round(s.centroid_px[1]))), (255, 0, 0), cv2.MARKER_CROSS, size, 2
        )
    for c in result.candidates:
        pt = (int(round(c.centroid_px[0])), int(round(c.centroid_px[1])))
        cv2.drawMarker(out, pt, (0, 255, 0), cv2.MARKER_CROSS, size + 4, 2)
        cv2.putText(out, str(c.id), (pt[0] + 4, pt[1] - 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 255, 0), 1, cv2.LINE_AA)
    return out
