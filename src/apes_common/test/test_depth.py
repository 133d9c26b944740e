"""Ranges of image regions from a registered depth image, against hand-computed pinhole geometry."""

import math

import numpy as np
import pytest

from apes_common.depth import MIN_VALID_FRAC, DepthBuffer, depth_metres, depth_millimetres, region_range
from apes_common.geometry import PinholeCamera

CAMERA = PinholeCamera(width=80, height=60, fx=50.0, fy=50.0, cx=40.0, cy=30.0)


def box(v0, v1, u0, u1, shape=(60, 80)):
    m = np.zeros(shape, dtype=bool)
    m[v0:v1, u0:u1] = True
    return m


def test_region_on_the_axis_of_a_wall_is_its_depth():
    depth = np.full((60, 80), 2.0, dtype=np.float32)
    # pixels 39 and 40 have centres 0.5 px either side of the axis: ray length sqrt(1 + (0.5/50)^2)
    assert region_range(depth, box(29, 31, 39, 41), CAMERA) == pytest.approx(2.0 * math.sqrt(1 + 2 * 0.01**2))


def test_off_axis_region_is_the_distance_along_its_ray():
    depth = np.full((60, 80), 3.0, dtype=np.float32)
    # one pixel whose centre is (u, v) = (70.5, 30.5): x = 30.5/50 = 0.61, y = 0.01
    r = region_range(depth, box(30, 31, 70, 71), CAMERA)
    assert r == pytest.approx(3.0 * math.sqrt(1 + 0.61**2 + 0.01**2))


def test_median_ignores_a_minority_of_far_pixels_and_invalid_ones():
    depth = np.full((60, 80), 2.0, dtype=np.float32)
    depth[29:31, 39:40] = 9.0  # 2 of 8 pixels behind the object
    depth[31, 39:41] = np.nan  # 2 of 8 without depth
    mask = box(29, 33, 39, 41)
    assert region_range(depth, mask, CAMERA) == pytest.approx(2.0, rel=0.01)  # rays within 3 deg of the axis


def test_too_few_valid_pixels_give_no_range():
    depth = np.full((60, 80), np.inf, dtype=np.float32)
    mask = box(25, 35, 35, 45)  # 100 pixels about the axis
    need = int(MIN_VALID_FRAC * 100)
    depth[25:35, 35:45].flat[: need - 1] = 1.5
    assert math.isnan(region_range(depth, mask, CAMERA))
    depth[25:35, 35:45].flat[:need] = 1.5
    assert region_range(depth, mask, CAMERA) == pytest.approx(1.5, rel=0.01)
    assert math.isnan(region_range(depth, np.zeros((60, 80), bool), CAMERA))


def test_uint16_millimetres_and_a_depth_image_of_another_resolution():
    depth_mm = np.full((30, 40), 2500, dtype=np.uint16)  # half the colour resolution
    depth_mm[:, :20] = 0  # left half: no depth
    r = region_range(depth_mm, box(28, 32, 60, 64), CAMERA)
    x = (31.0 - 20.0) / 25.0  # the mask at half resolution covers pixels u 30, 31, v 14, 15 (centres 30.5, 31.5)
    assert r == pytest.approx(2.5 * math.sqrt(1 + x * x), rel=0.01)
    assert math.isnan(region_range(depth_mm, box(28, 32, 0, 30), CAMERA))


def test_millimetres_round_trip_to_the_nearest_millimetre():
    metres = np.array([[1.2344, 1.2346, np.nan, 0.0], [-1.0, np.inf, 70.0, 0.0004]], dtype=np.float32)
    mm = depth_millimetres(metres)
    assert mm.dtype == np.uint16
    assert mm.tolist() == [[1234, 1235, 0, 0], [0, 0, 0, 0]]  # 70 m and 0.4 mm: no return, as on the camera
    back = depth_metres(mm)
    assert back[0, :2] == pytest.approx([1.234, 1.235]) and np.isnan(back[0, 2:]).all() and np.isnan(back[1]).all()
    assert depth_millimetres(mm).tolist() == mm.tolist()  # millimetres in, the same out


def test_bad_depth_images_are_refused():
    with pytest.raises(ValueError, match="2-D"):
        depth_metres(np.zeros((4, 4, 3), dtype=np.float32))
    with pytest.raises(ValueError, match="uint16 millimetres"):
        depth_metres(np.zeros((4, 4), dtype=np.int32))
    d = depth_metres(np.array([[0.0, -1.0], [np.inf, 1.25]], dtype=np.float32))
    assert np.isnan(d[0, 0]) and np.isnan(d[0, 1]) and np.isnan(d[1, 0]) and d[1, 1] == 1.25


def test_depth_buffer_pairs_by_nearest_stamp_within_the_tolerance():
    buf = DepthBuffer(match_s=0.04, max_len=3)
    for t in (10.0, 10.1, 10.2):
        buf.add(t, f"d{t}")
    assert buf.nearest(10.11) == "d10.1" and buf.nearest(10.23) == "d10.2"
    assert buf.nearest(10.15, wait=False) is None  # 0.05 s from either
    buf.add(10.3, "d10.3")  # the oldest (10.0) leaves the buffer of 3
    assert buf.nearest(10.0, wait=False) is None


class FakeTime:
    """A DepthBuffer's clock and wait: each wait is logged, runs what the test scheduled for it (an arrival) or
    else lets its whole timeout pass."""

    def __init__(self):
        self.now = 0.0
        self.waits: list[float] = []
        self.arrivals: list = []  # what each wait brings in turn, e.g. a depth image added meanwhile

    def clock(self) -> float:
        return self.now

    def wait(self, timeout: float) -> None:
        self.waits.append(timeout)
        if self.arrivals:
            self.now += 0.1
            self.arrivals.pop(0)()
        else:
            self.now += timeout


def test_depth_buffer_waits_for_a_live_stream_that_is_behind_but_not_for_a_dead_one():
    fake = FakeTime()
    buf = DepthBuffer(match_s=0.5, clock=fake.clock, wait=fake.wait)
    buf.add(100.0, "old")
    fake.arrivals.append(lambda: buf.add(100.8, "late"))
    assert buf.nearest(100.8) == "late"  # the stream (latest 100.0, within a second) was behind: waited for it
    assert fake.waits == [0.5]
    assert buf.nearest(200.0) is None  # the stream stopped long before that stamp: no wait
    assert fake.waits == [0.5]
    fake.waits.clear()
    assert buf.nearest(101.5) is None  # live and behind, but nothing comes: gives up after match_s
    assert sum(fake.waits) == pytest.approx(0.5)
    fake.waits.clear()
    fake.arrivals.append(lambda: buf.add(100.9, "not yet"))  # still behind: it waits on for the rest of match_s
    assert buf.nearest(101.5) is None
    assert fake.waits == pytest.approx([0.5, 0.4])
    assert buf.nearest(101.5, wait=False) is None and len(fake.waits) == 2
    with pytest.raises(ValueError):
        DepthBuffer(match_s=-1.0)


def test_depth_buffer_wakes_a_waiting_reader_when_the_depth_image_comes():
    # Real threads and the buffer's own condition; the clock stands still, so the reader waits until the item
    # comes, however slow the machine: the order of events is what is asserted.
    import threading

    buf = DepthBuffer(match_s=0.5, clock=lambda: 0.0)
    buf.add(100.0, "old")
    got = []
    reader = threading.Thread(target=lambda: got.append(buf.nearest(100.8)))
    reader.start()
    reader.join(0.05)
    assert reader.is_alive() and got == []  # nothing at 100.8 yet: it waits
    buf.add(100.8, "late")
    reader.join()
    assert got == ["late"]
