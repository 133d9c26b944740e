"""The steadiness rule of temporal coherence: a track becomes an object candidate only while its size and place on
the sphere stay steady (TrackSteadiness), beyond the thesis's lifespan count (tracking.SegmentTracker.coherent).

The pipeline measures every segmentation level's nodes in one update (track ids are unique across levels), through
NodeViews, the few node attributes the rule reads.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from apes_common.geometry import directions_to_pixels, pixels_to_directions
from attentive_robot.discovery.rag import RegionGraph

if TYPE_CHECKING:
    from attentive_robot.discovery.pipeline import DiscoveryParams


@dataclass
class NodeViews:
    """What TrackSteadiness reads of a frame's nodes, of one level or of several concatenated (all seen by one
    camera at one head angle): one update for every level costs a third of one per level."""

    solid_angle: np.ndarray  # (n,) sr
    pan: np.ndarray
    tilt: np.ndarray
    angular_radius: np.ndarray
    bbox: np.ndarray | None = None  # (n, 4) x, y, w, h in input pixels; None: the box edges cannot be measured
    centroid: np.ndarray | None = None  # (n, 2) u, v in input pixels
    radius_px: np.ndarray | None = None
    quantum: np.ndarray | None = None  # (n,) one pixel of the node's segmentation in input pixels
    camera: object = None

    @classmethod
    def of(cls, graph) -> NodeViews:
        """From a RegionGraph (or anything with its attributes; the box ones are optional)."""
        if isinstance(graph, NodeViews):
            return graph
        views = cls(graph.solid_angle, graph.pan, graph.tilt, graph.angular_radius)
        if getattr(graph, "bbox", None) is not None:
            camera = graph.grid.camera
            quantum = np.full(len(graph.solid_angle), camera.width / graph.labels.shape[1])
            views = replace(
                views,
                bbox=graph.bbox,
                centroid=graph.centroid,
                radius_px=graph.radius_px,
                quantum=quantum,
                camera=camera,
            )
        return views

    @classmethod
    def concat(cls, parts: list[NodeViews]) -> NodeViews:
        def cat(name):
            return np.concatenate([getattr(p, name) for p in parts])

        views = cls(cat("solid_angle"), cat("pan"), cat("tilt"), cat("angular_radius"))
        if parts and all(p.bbox is not None for p in parts):
            views = replace(
                views,
                bbox=cat("bbox"),
                centroid=cat("centroid"),
                radius_px=cat("radius_px"),
                quantum=cat("quantum"),
                camera=parts[0].camera,
            )
        return views


def box_edges(nodes: NodeViews, head: tuple[float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pan, tilt) (n, 4) of the midpoints of each node's box edges (left, right, top, bottom; on the rows and
    columns of its centroid) seen at the head angles, and their image coordinates (n, 4): u of the left and right
    edges, v of the top and bottom ones (input pixels)."""
    x, y, w, h = (nodes.bbox[:, k].astype(float) for k in range(4))
    cu, cv = nodes.centroid[:, 0], nodes.centroid[:, 1]
    u = np.stack([x, x + w, cu, cu], axis=1)
    v = np.stack([cv, cv, y, y + h], axis=1)
    pan, tilt = pixels_to_directions(nodes.camera, u, v, head[0], head[1])
    return pan, tilt, np.stack([x, x + w, y, y + h], axis=1)


def _lookup(keys: np.ndarray, queries: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, found) of queries in the sorted array keys (rows clipped where not found)."""
    rows = np.minimum(np.searchsorted(keys, queries), max(keys.size - 1, 0))
    found = keys[rows] == queries if keys.size else np.zeros(queries.size, bool)
    return rows, found


def _running_means(mean: np.ndarray, value: np.ndarray, alpha: float) -> np.ndarray:
    """Exponential running means, elementwise; NaN stands for no value (yet): a NaN value leaves the mean as it is."""
    return np.where(np.isnan(value), mean, np.where(np.isnan(mean), value, mean + alpha * (value - mean)))


@dataclass(frozen=True)
class SteadinessMeasures:
    """One track's running means (None: never measured) and whether it was reported."""

    area_change: float | None
    position_change: float | None
    edge_change: float | None
    confirmed: bool


# Per-track state of TrackSteadiness, one array each (row i: track ids[i]); NaN where there is no value.
_STATE_SHAPES = {
    "omega": (),  # solid angle at the last observation
    "pan": (),
    "tilt": (),
    "radius": (),  # angular radius at the last observation
    "at_border": (),
    "head": (2,),  # head angles at the last observation
    "area_change": (),  # running mean of the relative solid-angle change between observations
    "position_change": (),  # running mean of the centroid jump in radii
    "edge_change": (),  # running mean of the jump of the edges away from the border, in radii
    "confirmed": (),  # reported once: stays a candidate while tracked
    "has_edges": (),  # its last observation was at the border with its box edges measured
    "sides": (4,),  # touches the left, right, top, bottom image border
    "edge_pan": (4,),  # directions of its box's edge midpoints
    "edge_tilt": (4,),
    "radius_px": (),
    "first_stamp": (),  # the stamp of its first observation
}
_BOOL_STATE = ("at_border", "confirmed", "has_edges", "sides")


class TrackSteadiness:
    """A coherence rule that asks more of a track than its lifespan: a steady size and place on the sphere.

    Between consecutive observations of a track it measures the relative change of the solid angle and the jump of
    the centroid direction in units of the angular radius, and keeps exponential running means of both (weight
    `alpha` for the newest). A track is steady while both means are within their limits; one never measured yet
    counts as steady. Real footage motivates it: on vtest.avi three in four new tracks at a lost track's place come
    from a segment that split or merged (its area changed by more than half), and such tracks keep flickering.

    A segment that touches the image border while the head turns grows or shrinks as it enters or leaves the view
    without being unsteady, so its size and centroid are not measured then. Its edges away from the border are
    (`sides` given): a surface entering the view keeps them where they are on the sphere, a segment that splits or
    merges from frame to frame does not. Each such edge of the box (left, right, top, bottom) seen at the previous
    frame is projected into this frame's image at this frame's head angles, and its jump (along u for the left and
    right edges, v for the top and bottom ones) in radii is the position change. On vtest.avi seen through a window
    that slides across it with the head angle to match (the robot panning in front of a real room) border segments
    are most of the id switches. Without `sides`, or with no edge away from the border in both frames, such an
    observation is not measured. With a still head a border segment has no excuse: it is measured as any other.

    Once a track has been reported (`confirm`) it stays steady while tracked (hysteresis), so a candidate does not
    blink in and out as its running means hover about the limits.
    """

    # The state is kept as arrays over the tracks, not one object per track: the rule runs on every node of
    # every level and frame, and per-node Python cost 2 ms a frame (a third of the pipeline's besides
    # segmentation).

    def __init__(self, params: DiscoveryParams):
        """The limits of params (DiscoveryParams checks their ranges): steady_max_area_change (0 turns the rule off:
        then build none), steady_max_position_change, steady_alpha (`alpha`) and steady_max_edge_change (the limit
        on the edges of border segments while the head turns; 0: not measured)."""
        if not params.steady_max_area_change > 0:
            raise ValueError("steady_max_area_change is 0: the steadiness rule is off, build no TrackSteadiness")
        self.max_area_change = float(params.steady_max_area_change)
        self.max_position_change = float(params.steady_max_position_change)
        self.max_edge_change = float(params.steady_max_edge_change)
        self.alpha = float(params.steady_alpha)
        self.reset()

    def reset(self) -> None:
        self._ids = np.zeros(0, np.int64)  # sorted
        self._s = {
            key: np.zeros((0, *shape), bool if key in _BOOL_STATE else float) for key, shape in _STATE_SHAPES.items()
        }

    def __contains__(self, track_id: int) -> bool:
        return bool(self._rows(np.array([track_id]))[1][0])

    def measures(self, track_id: int) -> SteadinessMeasures | None:
        """A track's running means, or None for a track without state."""
        row, found = self._rows(np.array([track_id]))
        if not found[0]:
            return None
        means = [float(self._s[key][row[0]]) for key in ("area_change", "position_change", "edge_change")]
        return SteadinessMeasures(*(None if math.isnan(m) else m for m in means), bool(self._s["confirmed"][row[0]]))

    def _rows(self, track_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rows, found) of these tracks in the state arrays (rows clipped where not found)."""
        return _lookup(self._ids, np.asarray(track_ids, np.int64))

    def update(
        self,
        track_ids: np.ndarray,
        graph: RegionGraph | NodeViews,
        at_border: np.ndarray,
        head: tuple[float, float],
        alive: Iterator[int] | set[int] | None = None,
        sides: np.ndarray | None = None,
        stamp: float | None = None,
    ) -> np.ndarray:
        """Measure this frame's nodes (track_ids[j] is node j's track, each at most once); returns which nodes are
        steady (bool (n,)).

        at_border (n,) bool: the node touches the image border. sides (n, 4) bool, optional: which borders (left,
        right, top, bottom); with it, and max_edge_change > 0, a border node is measured by its other edges while
        the head turns (graph then needs bbox, centroid, radius_px and its camera, see the class docstring). alive:
        the tracks the tracker still keeps; the state of the others is dropped. stamp: the frame's time (s), kept
        as a new track's first sighting (`ages`); where time went back (a bag replayed from its start), a track's
        first sighting moves to now.
        """
        track_ids = np.asarray(track_ids, np.int64)
        n = track_ids.size
        st = self._s
        graph = NodeViews.of(graph)
        border = np.asarray(at_border, bool)
        omega = np.asarray(graph.solid_angle, float)[:n]
        pan, tilt = np.asarray(graph.pan, float)[:n], np.asarray(graph.tilt, float)[:n]
        radius = np.asarray(graph.angular_radius, float)[:n]
        head_now = np.array([float(head[0]), float(head[1])])
        rows, found = self._rows(track_ids)
        known, r = np.flatnonzero(found), rows[found]
        with_edges = sides is not None and self.max_edge_change > 0 and bool(np.any(border)) and graph.bbox is not None
        if with_edges:
            edge_pan, edge_tilt, edge_px = box_edges(graph, head)
        if stamp is not None:
            first = st["first_stamp"][r]
            st["first_stamp"][r] = np.where(first > stamp, stamp, first)  # time went back (NaN compares False)
        # A border segment grows and shrinks as it enters or leaves the view while the head turns: excused.
        moved = np.abs(head_now[0] - st["head"][r, 0]) + np.abs(head_now[1] - st["head"][r, 1]) > 1e-6
        excused = (border[known] | st["at_border"][r]) & moved
        area = np.abs(omega[known] - st["omega"][r]) / np.maximum(np.maximum(omega[known], st["omega"][r]), 1e-12)
        dpan = np.abs((pan[known] - st["pan"][r] + math.pi) % (2.0 * math.pi) - math.pi)
        jump = np.hypot(dpan * np.cos(0.5 * (tilt[known] + st["tilt"][r])), tilt[known] - st["tilt"][r])
        jump /= np.maximum(np.maximum(radius[known], st["radius"][r]), 1e-9)
        edge = np.full(known.size, np.nan)
        by_edges = np.flatnonzero(excused & st["has_edges"][r]) if with_edges else np.zeros(0, np.int64)
        if by_edges.size:
            edge[by_edges] = self._edge_jumps(graph, known[by_edges], sides, edge_px, r[by_edges], head)
        a = self.alpha
        st["area_change"][r] = _running_means(st["area_change"][r], np.where(excused, np.nan, area), a)
        st["position_change"][r] = _running_means(st["position_change"][r], np.where(excused, np.nan, jump), a)
        st["edge_change"][r] = _running_means(st["edge_change"][r], edge, a)
        new = np.flatnonzero(~found)
        if new.size:
            r = self._append(track_ids[new], stamp)
            rows[new] = r
            if r.size and (np.diff(self._ids) <= 0).any():  # ids out of order (not so from a SegmentTracker)
                order = np.argsort(self._ids, kind="stable")
                self._ids = self._ids[order]
                self._s = st = {key: v[order] for key, v in st.items()}
                rows = np.searchsorted(self._ids, track_ids)
        st["omega"][rows], st["pan"][rows], st["tilt"][rows], st["radius"][rows] = omega, pan, tilt, radius
        st["at_border"][rows], st["head"][rows] = border, head_now
        st["has_edges"][rows] = border & with_edges
        if with_edges:
            at = rows[border]
            st["sides"][at] = sides[border]
            st["edge_pan"][at], st["edge_tilt"][at] = edge_pan[border], edge_tilt[border]
            st["radius_px"][at] = np.asarray(graph.radius_px, float)[border]

        def within(key: str, limit: float) -> np.ndarray:
            mean = st[key][rows]
            return np.isnan(mean) | (mean <= limit)

        steady = st["confirmed"][rows] | (
            within("area_change", self.max_area_change)
            & within("position_change", self.max_position_change)
            & within("edge_change", self.max_edge_change)
        )
        if alive is not None:
            _, keep = _lookup(np.sort(np.fromiter(alive, np.int64)), self._ids)  # np.isin costs more here
            if not keep.all():
                self._ids = self._ids[keep]
                self._s = {key: v[keep] for key, v in self._s.items()}
        return steady

    def _append(self, track_ids: np.ndarray, stamp: float | None) -> np.ndarray:
        """New rows for these tracks, never measured; returns their rows."""
        start = self._ids.size
        self._ids = np.concatenate([self._ids, track_ids])
        for key, shape in _STATE_SHAPES.items():
            fill = False if key in _BOOL_STATE else np.nan
            self._s[key] = np.concatenate([self._s[key], np.full((track_ids.size, *shape), fill)])
        self._s["first_stamp"][start:] = np.nan if stamp is None else stamp
        return np.arange(start, self._ids.size)

    def _edge_jumps(
        self, graph: NodeViews, js: np.ndarray, sides: np.ndarray, edge_px: np.ndarray, rows: np.ndarray, head
    ) -> np.ndarray:
        """(m,) the largest jump, in radii, of the box edges of nodes js that are away from the border in both frames
        (NaN where there is none): each node's edges of its previous observation (state rows) projected at this
        frame's head angles against where they are now (edge_px)."""
        st = self._s
        touched = sides[js] | st["sides"][rows]
        interior = touched[:, [1, 0, 3, 2]] & ~touched  # the edge opposite a border, away from it in both frames
        u, v, _ = directions_to_pixels(graph.camera, st["edge_pan"][rows], st["edge_tilt"][rows], *head)
        predicted = np.stack([u[:, 0], u[:, 1], v[:, 2], v[:, 3]], axis=1)
        # Less one working pixel: a box edge moves by whole pixels of the segmentation's image.
        jump = np.abs(edge_px[js] - predicted) - graph.quantum[js, None]
        finite = np.isfinite(jump)
        largest = np.where(interior & finite, np.maximum(jump, 0.0), 0.0).max(axis=1)
        radius = np.maximum(np.maximum(np.asarray(graph.radius_px, float)[js], st["radius_px"][rows]), 1e-9)
        # No edge away from the border, or one went behind the camera (a turn of 90 deg between two frames): none.
        unmeasured = ~interior.any(axis=1) | (interior & ~finite).any(axis=1)
        return np.where(unmeasured, np.nan, largest / radius)

    def ages(self, track_ids: np.ndarray, stamp: float) -> np.ndarray:
        """(n,) seconds since each track was first seen (0 where its first sighting had no stamp)."""
        rows, found = self._rows(track_ids)
        first = np.where(found, self._s["first_stamp"][rows] if self._ids.size else np.nan, np.nan)
        return np.where(np.isnan(first), 0.0, stamp - first)

    def confirmed(self, track_ids: np.ndarray) -> np.ndarray:
        """(n,) bool: which of these tracks were reported before."""
        rows, found = self._rows(track_ids)
        return found & (self._s["confirmed"][rows] if self._ids.size else False)

    def confirm(self, track_ids: np.ndarray) -> None:
        """These tracks were reported: they stay steady from now on."""
        rows, found = self._rows(track_ids)
        self._s["confirmed"][rows[found]] = True
