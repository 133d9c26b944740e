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
from attentive_robot.discovery.tracking import LOCK_MODES, NodeViews, SegmentTracker, TrackSteadiness

# A candidate nested this much or more in another level's larger one is the same region at a finer level.
NESTED_MAX_SHARE = 0.95


@dataclass
class DiscoveryParams:
    """Object-discovery parameters. Thesis values are the defaults where the thesis gives one (DESIGN.md table).

    seg_sigma, seg_k, seg_min_size: Felzenszwalb sigma, k and minimum segment size (px) at the 640x480 reference; the
        minimum size is scaled by area to the working resolution.
    working_width, working_height: the segmentation resolution. At 256x192 Felzenszwalb costs ~18 ms a frame on one
        core (640x480: ~130-160 ms) and still resolves objects of 1000 px at 640x480.
    seg_k_working: k used at the working resolution; None keeps seg_k. Tuned on the simulated lab: 600 at 256x192
        (fewer, object-sized segments; 400 and 1000 lose recall, as TOOLCHAIN's single-frame numbers suggest).
    sig_weights: position, area, colour, edge weights of the signature distance (eq. B.1) on normalised attributes
        (tracking.py defines the normalisation).
    seg_match_threshold: largest signature distance of a valid match (the thesis's tau_s as a match cost). Tuned:
        0.5 (lab, one level: 0.25 -> recall 0.62, 0.35 -> 0.65, 0.5 -> 0.68, 0.7 -> 0.68 with precision falling).
        It lets a segment that enters the view grow by half its solid angle between frames, and keeps two different
        neighbours apart unless they are alike in place, size and colour at once.
    track_window: how many previous region graphs an unmatched segment is tried against (tau_w).
    coherence_lifespan: lifespan (frames observed) at which a segment becomes an object candidate (tau_s).
    position_scale_deg: position normalisation of the signature; None means the camera's horizontal FOV.

    Beyond the thesis (measured on the simulated lab and lounge with evaluation.py's sweep):
    extra_levels: further segmentation levels, each (width, height, k, min_size) with min_size at the 640x480
        reference like seg_min_size, segmented from the working image and tracked on its own. Their coherent regions
        are candidates too unless they duplicate a candidate of an earlier level. One Felzenszwalb setting cannot
        fit small objects, large textured or shaded surfaces and objects next to similar colours at once: the
        coarse level (k 600, min 2000) keeps shaded walls, sofas and shelves whole; the fine one (k 200, min 1000)
        separates wooden furniture from a wooden floor. Each 128x96 level costs ~4 ms of segmentation and ~2 ms
        more. Recall / per-frame precision, lab and lounge: one level 0.75 / 0.67 and 0.67 / 0.63; with the
        coarse level 0.80 / 0.62 and 0.74 / 0.59; with both 0.83 / 0.59 and 0.77 / 0.55. () disables them.
    dedup_iou: a candidate of a later level whose IoU with a candidate of an earlier level exceeds this is dropped.
    merge_sliver_ratio: segments with fewer pixels per boundary pixel than this (one-pixel rims along strong edges,
        left by smoothing and resizing) are merged into their most similar neighbour; 0 disables.
    merge_delta_e, merge_max_edge: adjacent segments whose mean CIELAB colours differ by less than merge_delta_e
        (CIE76) and whose shared boundary is weaker than merge_max_edge (mean grey-level gradient per pixel) are
        merged. Off by default: on the lab every threshold tried (4 to 12) merged more distinct objects than it
        reunited, lowering recall.
    min_candidate_frac: segments covering less than this fraction of the image are not reported as candidates (they
        are still tracked). 0.005 is DESIGN's visibility threshold (on the lab only 16% of smaller candidates hit an
        object). 0.0075 since issue 14: with the rules below, 0.005 gives vtest.avi 17.7 candidates per frame
        instead of 12.8 and lowers pooled precision on the lab from 0.572 to 0.539 (recall 0.828 against 0.815).
        0 disables.

    For real footage (issue 14; the README's "Object discovery on real footage" has the diagnosis). Figures below are
    vtest.avi candidates per frame / id switches per minute / mean lifespan, and lab recall / pooled precision, with
    everything else as shipped (`./apes eval discovery`):
    reid_distance, reid_colour: a node left unmatched by both assignments takes over a track lost within the window
        (one-to-one, cheapest first) when the centroids are at most reid_distance equivalent-disk radii of the larger
        of the two apart and the mean colours differ by at most reid_colour (mean normalised CIELAB), whatever the
        sizes: on vtest.avi three in four new tracks at a lost track's place are the same surface split or merged
        with a neighbour (area changed by more than half). 0 disables. Off: 12.8 / 23 / 110 (on: 12.8 / 14 / 126);
        lab 0.814 / 0.570 (on: 0.815 / 0.572).
    steady_max_area_change, steady_max_position_change, steady_alpha: the steadiness rule (TrackSteadiness): running
        means (weight steady_alpha for the newest) of a track's relative size change and of its centroid jump on the
        sphere in angular radii must stay within these limits for it to become a candidate; border segments are not
        measured while the head turns; once reported it stays a candidate while tracked. steady_max_area_change 0
        disables the rule (candidates by coherence_lifespan alone, as in the thesis): 26.0 / 193 / 81 and lab
        0.802 / 0.555. Without the hysteresis 4.4 / 14 / 84 and lab recall 0.657: candidates blink.
    steady_max_edge_change: while the head turns, a border segment is measured by the box edges opposite the
        borders it touches (TrackSteadiness, `sides`): the running mean of their jump on the sphere, in radii less
        one working pixel, must stay within this limit. 0: not measured (border segments excused while the head
        turns). Measured (without track_partial_max_turn) on vtest.avi seen by a head panning at 5 deg/s
        (`--pan-window-speed-deg 5`), candidates / switches per minute / lifespan, and on the lab and lounge sweeps,
        recall / pooled precision: off 18.2 / 103 / 55, lab 0.815 / 0.572, lounge 0.768 / 0.518; 0.15: 14.1 / 45 /
        61, lab 0.755 / 0.598, lounge 0.725 / 0.570; 0.3: 15.5 / 66 / 58, 0.787 / 0.591, 0.745 / 0.558; 0.45: 16.3
        / 79 / 56, 0.795 / 0.583, 0.751 / 0.550; 0.6: 16.8 / 84 / 56, 0.801 / 0.578, 0.759 / 0.536. 0.6 is the
        tightest limit that keeps the sweeps' recall targets (0.8, 0.75): the simulated surfaces' far edges move
        too, as their hidden parts come into view. With the tracking rule (track_partial_max_turn) as well, 0.3 and
        0.45 still cost the lab its recall (0.770, 0.783).
    track_partial_max_turn: the trackers do not compare the size of a segment cut by the image border while the
        head pans, i.e. turns between two frames by less than this share of the horizontal field of view (5.8 deg
        for the Xtion; 0: sizes always compared) (Signatures.partial): a surface that leaves the view and comes
        back, seen in part, keeps its track instead of starting a new one (at 20 deg/s 47 in 51 of the switches
        were such border segments). Over a saccade the view changes too much for position and colour alone: with
        no limit on the turn the lab exploration needed 9 movements to 80 % of the objects instead of 7.
        Shipped (with the edge limit 0.6): 5 deg/s 14.4 / 48 / 100, 20 deg/s 15.2 / 46 / 92, lab 0.820 / 0.571,
        lounge 0.758 / 0.513. Off: 16.8 / 84 / 56, 15.1 / 69 / 61, lab 0.801 / 0.578, lounge 0.759 / 0.536. On
        with the edge limit off: 16.6 / 56 / 101, 17.3 / 73 / 93, lab 0.827 / 0.562, lounge 0.767 / 0.505. A still
        head changes nothing: vtest.avi 12.8 / 14 / 126 either way.
    track_lock_mutual: "all", "partial" or "off": each tracking assignment first fixes the pairs of a segment and a
        track that are each other's cheapest match ("partial": only where one of the two is cut by the border while
        the head pans, i.e. where sizes are not compared), then assigns the rest for the most matches
        (tracking.gated_assignment). "off" (shipped, the thesis): the most matches first. With a gate as loose as
        0.5, and no size term for border segments while the head pans, the most matches can take a large surface's
        track away to make up one more match: through the window panning at 20 deg/s vtest.avi's floor changed its id
        13 times in 100 frames, handing its track to a piece near its centroid. Measured with `track_purity`
        (apes_eval.discovery.TrackPurity: the share of candidate-frames spent on their id's main object), off /
        partial / all: lab 0.562 / 0.685 / 0.731, lounge 0.554 / 0.683 / 0.743, office (never tuned on)
        0.596 / 0.729 / 0.746, studio (never tuned on) 0.568 / 0.713 / 0.759. Candidates per frame / switches per
        minute / lifespan:
        vtest.avi 12.8 / 14 / 126, 12.8 / 14 / 126 and 14.0 / 11 / 143; at 5 deg/s 14.4 / 48 / 100, 13.8 / 27 / 95
        and 13.4 / 28 / 91; at 20 deg/s 15.2 / 46 / 92, 11.6 / 22 / 86 and 12.7 / 34 / 91. Recall / pooled
        precision: lab 0.820 / 0.571, 0.818 / 0.581 and 0.812 / 0.584; lounge 0.758 / 0.513, 0.759 / 0.532 and
        0.759 / 0.532; office 0.761 / 0.467, 0.771 / 0.477 and 0.771 / 0.477; studio 0.814 / 0.492, 0.817 / 0.500
        and 0.813 / 0.493. A still camera changes nothing with "partial" (carphone, tree, Megamind: the same figures
        as off). The ids follow their objects, there are fewer candidates and fewer switches; the lifespans
        fall where the old assignment kept an id alive by handing it from one surface to the next. Not the default:
        the place model's figures, tuned with "off", move by a node or a match of each mission and fall below their
        targets (`./apes eval spm`, label accuracy / duplicates / match precision / coverage): "all" lab 0.870 /
        0.0 / 1.0 / 0.71, lounge 0.909 / 0.0 / 0.926 / 0.77; "partial" lab 0.96 / 0.043 / 1.0 / 0.82, lounge 1.0 /
        0.0 / 0.931 / 0.77 (off: 0.917 / 0.0 / 1.0 / 0.79 and 1.0 / 0.0 / 1.0 / 0.81); on the office and the studio
        "partial" gives the figures of off, "all" 1.0 / 0.1 / 1.0 / 0.53 and 0.917 / 0.0 / 0.833 / 0.65.
    track_drift_min_matches: the trackers move the previous frames' segments by the common motion of the view before
        matching (SegmentTracker.drift: the median shift on the sphere of the last frame's matches, those cut by the
        border while the head pans left out, with at least this many, where it stands out of their spread and the
        frame before agrees; 0: off). A static room keeps its directions, so on the robot it is 0 but where the
        whole view moves on the sphere: the head's angles late or early against the images while it turns, a head
        that reports wrong angles, footage read with `--pan-speed-deg`. There a neighbour of like size and colour
        lies nearer a segment's old place than the segment itself, and the assignment hands the tracks on. 5: the
        fewest shifts whose median means something. vtest.avi read with the head panning (`--pan-speed-deg`),
        candidates per frame / switches per minute / lifespan, off / 5: 20 deg/s 14.7 / 47 / 87, 13.3 / 32 / 109;
        5 deg/s 18.1 / 54 / 132, 18.7 / 56 / 146. Where the directions are right it changes nothing: vtest.avi
        still and the other still clips give the figures of off to the last digit, the window panning at 5 and 20
        deg/s 14.3 / 48 / 100 and 15.2 / 46 / 93 (off: the same), the sweeps the same recall, pooled precision and
        track purity, `./apes eval spm` lab 0.917 / 0.0 / 1.0 / 0.79 and lounge 1.0 / 0.0 / 1.0 / 0.81 (off: the
        same). The angles estimated from the images (`--estimate-motion`) through the window: 14.8 / 53 / 103 and
        13.7 / 43 / 94 (off: 14.8 / 53 / 103, 13.7 / 42 / 94). Tried first, the median whenever it stood out by 3
        standard errors, border segments included: 14.6 / 30 / 128 at 20 deg/s, but 59 switches a minute through
        the window panning at 20 deg/s (46 off).
    steady_lifespan: with the rule on, the lifespan at which a steady track becomes a candidate (in place of
        coherence_lifespan, which stays the thesis's 5 and applies with the rule off). 2: a track measured steady once
        is as good as one counted five times, and objects entering the view at 2 deg a frame are found sooner. 5 with
        the rule: 11.2 / 4 / 147 but lab recall 0.752.
    still_min_age_s: while the head is still (turned by less than one working pixel since the last frame), a steady
        track becomes a candidate only once it was first seen at least this long ago (s, by the frames' stamps;
        without a stamp the rule does not apply); a track already reported stays a candidate. 0 disables. A still head
        gives every object in view as much time as it needs, so there is no reason to report a track on its second
        frame. 0.4 s: the thesis's tau_s of 5 frames at 10 Hz, within the gaze loop's dwell (0.5 s) at any frame rate;
        a rule in seconds rather than frames keeps it so on a 30 Hz camera and in the simulator's slower one. The
        sweeps turn the head every frame, so their figures do not move (lab 0.820 / 0.571, lounge 0.758 / 0.513,
        office 0.761 / 0.467, studio 0.814 / 0.492; `./apes eval spm` and `eval exploration` unchanged). Off / 0.4 s
        / 5 frames instead of 0.4 s (tried first: still_lifespan), candidates per frame / switches per minute /
        lifespan: vtest.avi (10 fps) 12.8 / 14 / 126, 11.5 / 2.3 / 142, 11.2 / 3.8 / 147; clips never tuned on, cut
        short by their length or shots: Megamind.avi (24 fps, 270 frames) 8.5 / 32 / 62, 5.1 / 5.3 / 92, 6.5 / 16 /
        81; carphone (120 frames) 9.8 / 15 / 66, 5.7 / 15 / 88, 7.1 / 15 / 78; bikes 5.1 / 24 / 67, 2.5 / 6 / 87, 3.9
        / 12 / 82; bigbuckbunny (132 frames) 5.7 / 11 / 56, 3.1 / 0 / 84, 4.7 / 11 / 72. A panning head changes
        nothing (5 and 20 deg/s through the window: 14.3 / 48 / 100 and 15.2 / 46 / 93). A live `./apes demo` (the
        simulator's camera at about 8 Hz, saccades and dwells): 0.958 / 0.0 / 1.0 / 0.82 with it and without,
        discovery at the fixations recall 0.77 and 0.80, pooled precision 0.52 and 0.50 (a run's fixations vary);
        rerun on that mission's bag 12.5 / 38 / 16 against 12.8 / 39 / 16.
    sprawl_max_fill, sprawl_min_gradient: a region that fills less than sprawl_max_fill of its bounding box and whose
        mean grey-level gradient over its working pixels exceeds sprawl_min_gradient (grey levels per pixel) is not
        reported (`sprawling`; it is still tracked, and not spared once reported: most were compact then). 0 disables.
        Such a region snakes around other things and is busy inside: a union of pieces of several things, or the
        gaps of a textured surface. A sparse region that is smooth inside is kept: a table, a chair, a plant or a
        floor seen around the furniture on it. On the lab sweep, candidates filling under 0.2 of their box hit an
        object 12 % of the time, 0.2-0.35 16 %, over 0.7 80 %. Fill alone costs the lounge its recall (under 0.3:
        0.736; its tables and plants); texture alone (a grey-level spread over 30) costs the lab (0.71). Tuned on
        the lab and the lounge (recall / pooled precision, off: 0.820 / 0.571 and 0.758 / 0.513), checked on the
        office and the studio (0.761 / 0.467 and 0.814 / 0.492): fill 0.2 and gradient 8: 0.815 / 0.612, 0.754 /
        0.530, 0.761 / 0.496, 0.813 / 0.510; 0.3 and 12: 0.813 / 0.660, 0.753 / 0.534, 0.761 / 0.507, 0.810 / 0.511
        (every scene over 0.5 pooled), track purity 0.629 / 0.572 / 0.613 / 0.579 (off: 0.562 / 0.554 / 0.596 /
        0.568). Spared once reported (hysteresis) it keeps little: lab 0.819 / 0.600, office 0.761 / 0.476.
        vtest.avi 10.9 / 2.3 / 141 (off: 11.5 / 2.3 / 142); at 5 and 20 deg/s through the window 12.4 / 51 / 99 and
        13.3 / 54 / 94 (off: 14.3 / 48 / 100 and 15.2 / 46 / 93): fewer candidates, a few more switches where a
        sprawling candidate was one before. It costs under 1 ms a frame (a Sobel and a weighted bincount per level).
        Not the default (0 shipped; 0.3 and 12 are the values to try): the place model falls below its targets
        (`./apes eval spm` lab 0.870 / 0.05 / 1.0 / 0.71, lounge 0.909 / 0.05 / 0.889 / 0.77) and loses coverage on
        every place, the unseen ones too (office 0.58 to 0.53, studio 0.65 to 0.47: eight objects lose their named
        node, two gain one), though `./apes eval exploration` (lab: objects found 0.90, 6 movements to 80 % against
        7) and `eval recognition` (mean precision 0.988, unknown 0.891) hold.
    sprawl_max_frac: the sprawl rule holds back only regions under this share of the image (0: any size). The
        small ones are the least precise (under 1 % of the image 0.13-0.30 of them hit an object, 2-3 % 0.33-0.42,
        over 20 % 0.92-0.99) and a small crop that is mostly other things' pixels is what recognition can name
        least, while large sparse regions (tables, floors around furniture) were what the place model lost with
        the rule at any size. 0.03 with fill 0.3 and gradient 10 (tuned offline on the lab and the lounge,
        checked on the office and the studio): recall / pooled precision lab 0.820 / 0.630, lounge 0.754 / 0.531,
        office 0.760 / 0.503, studio 0.811 / 0.507 (every scene over 0.5 pooled; gradient 8: lounge recall 0.751,
        office 0.507; 12: office 0.498); vtest.avi 11.0 / 2.3 / 141, window at 20 deg/s 13.6 / 51 / 93. Not the
        default either: `./apes eval spm` lab 0.955 / 0.0 / 0.917 (12 matches) / 0.75 (match precision under its
        target), lounge 0.952 / 0.0 / 1.0 / 0.77, office 1.0 / 0.0 / 1.0 / 0.58, studio 0.786 / 0.0 / 0.833 / 0.61
        (off: 0.917 / 0.0 / 1.0 / 0.79, 1.0 / 0.0 / 1.0 / 0.81, 0.917 / 0.0 / 1.0 / 0.58, 0.917 / 0.0 / 1.0 /
        0.65): better on one place, worse on three. With track_lock_mutual "partial" too: sweeps 0.807 / 0.642,
        0.753 / 0.550, 0.770 / 0.511, 0.811 / 0.513, `eval spm` lab 0.957 / 0.0 / 0.917 / 0.79, lounge 0.913 /
        0.048 / 0.885 / 0.81.
    range_jump: with a registered depth image (`process(..., depth=)`), every level's segments are cut where the
        range between neighbouring pixels jumps by more than this share of the nearer one
        (segmentation.split_at_range_jumps): colour cannot part touching things of one colour, their ranges can.
        0: off; without depth it does nothing (real footage, a camera without depth). 0.1, chosen from the geometry
        (a floor 5 m away changes its range by about 2 % a working pixel) and not tuned. Alone (nested_min_share
        0): recall / pooled precision lab 0.827 / 0.606, lounge 0.823 / 0.556, office 0.789 / 0.494, studio 0.839 /
        0.487 (both off: 0.820 / 0.571, 0.758 / 0.513, 0.761 / 0.467, 0.814 / 0.492). The lounge's table and chairs
        of one brown, hit in 12 of the 256 frames they are visible in without it, are what it parts. A
        structured-light camera's shadows (short runs of a row without returns) first take the farther end's range
        (segmentation.fill_shadows), so they cut at the near object's edge instead of joining it to what lies
        behind. Shipped with nested_min_share 0.5 (below); the figures of the other fields were measured before,
        with both off.
    nested_min_share: a candidate of which at least this share, and less than NESTED_MAX_SHARE (0.95), lies inside a
        larger candidate of another level is not reported (0: off). Where two levels disagree on a boundary the
        smaller candidate holds a part of the larger one and part of its surroundings: such candidates hit an object
        21-31 % of the time, against 56-65 % for candidates nested under half (`precision_breakdown`); nested 0.95
        or more they are the same region at a finer level. 0.5 with range_jump 0.1 (shipped): recall / pooled
        precision lab 0.819 / 0.640, lounge 0.805 / 0.596, office 0.770 / 0.534, studio 0.831 / 0.513, every place
        over its targets (without range_jump it costs the lounge's recall: 3 % of its hit object-frames);
        vtest.avi 9.8 / 3.8 / 140 (both off: 11.5 / 2.3 / 142). `./apes eval spm --start-pans=-30,0,30` on the four
        places, 12 missions each way, pooled label accuracy / match precision / mean coverage / mean duplicates:
        0.944 / 0.956 / 0.662 / 0.018 against 0.936 / 0.947 / 0.668 / 0.011 with both off (README).
    agreement_levels, agreement_iou: candidates of these levels must overlap a region (candidate or not) of another
        level by IoU > agreement_iou. (2,), the fine level (k 200): its candidates hit an object 19-34 % of the time on
        the simulated scenes, against 61-64 % for level 0. Off: 16.2 / 17 / 123, lab 0.831 / 0.534, lounge pooled
        precision 0.465 (on: 0.518). Indices of missing levels are ignored. (1, 2), the coarse level as well: lab
        0.806 / 0.600, lounge 0.739 / 0.533 (recall under its target), office 0.732 / 0.476, studio 0.805 / 0.510.
    Tried and not shipped (same figures): working resolutions at the video's own aspect ratio, same pixel count (the
    levels are 4:3 whatever the input): carphone_pristine.mp4 (11:9) 11.8 / 60 / 53 against 9.8 / 15 / 66, bikes.mp4
    (2.35:1) 5.0 / 12 / 61 against 5.1 / 24 / 67; dropping every candidate that touches the image border (more than half
    of vtest.avi's candidates): 0.9 / 4 / 98 but lab recall 0.181, walls and floor always touch it; dedup_iou 0.5: 10.3
    / 14 / 123 but lab recall 0.792 (lounge 0.749); merge_delta_e 4 (merging similar neighbours): 13.0 / 11 / 131 but
    lab recall 0.775; seg_sigma 1.0 (more smoothing against sensor noise): 12.2 / 12 / 127 but lab recall 0.758; limits
    on texture (mean gradient): vtest.avi is textured almost everywhere (37.8 of its 43.6 candidates per frame have a
    mean gradient above 8 grey levels per pixel).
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
        if len(self.sig_weights) != 4:
            raise ValueError(f"sig_weights must have 4 entries, got {self.sig_weights}")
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


class DiscoveryPipeline:
    """Stateful per-frame discovery. Not thread-safe: one instance per camera stream."""

    def __init__(self, params: DiscoveryParams | None = None, camera: PinholeCamera | None = None):
        self.params = params or DiscoveryParams()
        self.camera = camera or PinholeCamera.xtion()
        p = self.params
        scale = self.camera.hfov if p.position_scale_deg is None else math.radians(p.position_scale_deg)
        ids = itertools.count()

        def tracker() -> SegmentTracker:
            return SegmentTracker(
                p.sig_weights,
                p.seg_match_threshold,
                p.track_window,
                p.coherence_lifespan,
                scale,
                ids,
                p.reid_distance,
                p.reid_colour,
                p.track_lock_mutual,
                p.track_drift_min_matches,
            )

        # One steadiness for every level: track ids are unique across levels.
        self.steadiness: TrackSteadiness | None = None
        if p.steady_max_area_change > 0:
            self.steadiness = TrackSteadiness(
                p.steady_max_area_change, p.steady_max_position_change, p.steady_alpha, p.steady_max_edge_change
            )
        self.levels = [
            _Level(
                0,
                GraphSegmenter(
                    p.seg_sigma, p.seg_k, p.seg_min_size, p.working_width, p.working_height, p.seg_k_working
                ),
                tracker(),
            )
        ]
        for i, (w, h, k, min_size) in enumerate(p.extra_levels, start=1):
            self.levels.append(_Level(i, GraphSegmenter(p.seg_sigma, p.seg_k, min_size, w, h, k), tracker()))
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
