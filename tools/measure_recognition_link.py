#!/usr/bin/env python3
"""What recognition on a second host costs: bytes per fixation on the network and the fixation-to-labels delay.

    source tools/env.sh && python tools/measure_recognition_link.py [--calls 10] [--scene lab] [--no-delays]

On a simulated 640x480 image (apes_sim, the scene's first object in view) with the scene's objects as candidates
(bbox, mono8 mask crop, area: what discovery sends with send_masks):
* sizes: the serialized exploration/fixation message (what the robot sends to the recogniser per fixation), the
  recognize_image request, and the recognition/labelled_candidates message that comes back;
* compression: JPEG and PNG (cv2.imencode) of the image: bytes, encode and decode time, and whether the recogniser's
  labels on the decoded image differ; the link time a raw image takes at a few link rates, against the encode +
  decode time;
* delays: a roscore of its own (a free port) and the recogniser node started through tools/env-loader.sh, once with
  ROS_IP=127.0.0.2 (a second loopback address, "another host") and once with ROS_HOSTNAME=localhost (this host);
  the median over --calls of the recognize_image round trip and of fixation published -> labelled candidates
  received, next to the recogniser's own time in this process. Loopback has no link delay: what differs from a real
  network is the link time of the bytes above.
"""

from __future__ import annotations

import argparse
import io
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import cv2
import numpy as np

from apes_common.processes import interrupt

ROOT = Path(__file__).resolve().parents[1]
ENV_LOADER = ROOT / "tools" / "env-loader.sh"
LINK_MBIT = (1000, 100, 20)  # wired gigabit, fast Ethernet, a Wi-Fi link's real throughput


def size_of(msg) -> int:
    buf = io.BytesIO()
    msg.serialize(buf)
    return len(buf.getvalue()) + 4  # TCPROS: a 4-byte length before each message


def median_ms(fn, n: int) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000 * statistics.median(times)


def sim_fixation(scene: str):
    """The Fixation message of a simulated view, its image and its candidates ((x, y, w, h), mask crop, area)."""
    from sensor_msgs.msg import RegionOfInterest

    from apes_common.ros_msgs import camera_info_msg, image_msg
    from apes_sim.world import SimWorld
    from attentive_robot.msg import Fixation, ObjectCandidate

    with SimWorld(scene) as world:
        objects = world.objects()
        pan, tilt = objects[0].direction
        frame = world.render(pan, tilt)
    cands = []
    for obj in objects:
        mask = frame.instance == obj.id
        area = int(mask.sum())
        if not obj.source.startswith("objects[") or area < 400:
            continue
        ys, xs = np.nonzero(mask)
        x, y, w, h = int(xs.min()), int(ys.min()), int(xs.max() - xs.min()) + 1, int(ys.max() - ys.min()) + 1
        cands.append(((x, y, w, h), mask[y : y + h, x : x + w], area))
    msg = Fixation(index=0, base_point=0, pan=frame.pan, tilt=frame.tilt, source="apf")
    msg.header.frame_id = "base_link"
    msg.image = image_msg(frame.rgb, "rgb8", None, "camera_optical_frame")
    msg.camera_info = camera_info_msg(frame.camera, None, "camera_optical_frame")
    for k, ((x, y, w, h), crop, area) in enumerate(cands):
        roi = RegionOfInterest(x_offset=x, y_offset=y, width=w, height=h)
        mask = image_msg(crop.astype(np.uint8) * 255, "mono8")
        msg.candidates.append(ObjectCandidate(id=k, area_px=area, bbox=roi, mask=mask))
    return msg, frame.rgb, cands


def sizes(msg, rgb, cands, recognizer) -> dict:
    from sensor_msgs.msg import RegionOfInterest

    from apes_common.ros_msgs import image_msg
    from object_recognition.msg import LabelledCandidate, LabelledCandidateArray
    from object_recognition.srv import RecognizeImageRequest

    rois = [RegionOfInterest(x_offset=x, y_offset=y, width=w, height=h) for (x, y, w, h), _, _ in cands]
    results = recognizer.recognize(rgb, [b for b, _, _ in cands], None, [a for _, _, a in cands])
    reply = LabelledCandidateArray(fixation_index=0, backbone=recognizer.bundle.backbone)
    for c, r in zip(msg.candidates, results, strict=True):
        reply.candidates.append(
            LabelledCandidate(candidate=c, label=r.label, probability=r.probability, feature=r.feature.tolist())
        )
    return {
        "fixation": size_of(msg),
        "image": size_of(msg.image),
        "masks": sum(size_of(c.mask) for c in msg.candidates),
        "camera_info": size_of(msg.camera_info),
        "recognize_image request": size_of(RecognizeImageRequest(image=image_msg(rgb, "rgb8"), rois=rois)),
        "labelled_candidates reply": size_of(reply),
        "features in the reply": sum(4 * len(c.feature) for c in reply.candidates),
    }


def compression(rgb, cands, recognizer, n: int) -> list[tuple]:
    """(name, bytes, encode ms, decode ms, labels that differ from the raw image's, max probability change)."""
    bgr = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    boxes, areas = [b for b, _, _ in cands], [a for _, _, a in cands]
    raw = recognizer.recognize(rgb, boxes, None, areas)
    out = []
    for name, ext, opts in (
        ("jpeg q95", ".jpg", [cv2.IMWRITE_JPEG_QUALITY, 95]),
        ("jpeg q80", ".jpg", [cv2.IMWRITE_JPEG_QUALITY, 80]),
        ("png level 1", ".png", [cv2.IMWRITE_PNG_COMPRESSION, 1]),
        ("png level 3", ".png", [cv2.IMWRITE_PNG_COMPRESSION, 3]),
    ):
        ok, enc = cv2.imencode(ext, bgr, opts)
        assert ok
        enc_ms = median_ms(lambda ext=ext, opts=opts: cv2.imencode(ext, bgr, opts), n)
        dec_ms = median_ms(lambda enc=enc: cv2.imdecode(enc, cv2.IMREAD_COLOR), n)
        back = cv2.cvtColor(cv2.imdecode(enc, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
        got = recognizer.recognize(back, boxes, None, areas)
        changed = sum(a.label != b.label for a, b in zip(raw, got, strict=True))
        dp = max(abs(a.probability - b.probability) for a, b in zip(raw, got, strict=True))
        out.append((name, int(enc.size), enc_ms, dec_ms, changed, dp))
    return out


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Recogniser:
    """The recogniser node in a process of its own under namespace ns, at ROS_IP=ip or at ROS_HOSTNAME=localhost."""

    def __init__(self, ns: str, ip: str | None):
        env = {k: v for k, v in os.environ.items() if k not in ("ROS_HOSTNAME", "ROS_IP", "ROS_NAMESPACE")}
        env.update({"ROS_IP": ip} if ip else {"ROS_HOSTNAME": "localhost"})
        self.log = tempfile.TemporaryFile(mode="w+")
        cmd = [str(ENV_LOADER), "rosrun", "object_recognition", "recognizer", f"__ns:={ns}"]
        self.proc = subprocess.Popen(cmd, env=env, stdout=self.log, stderr=subprocess.STDOUT)

    def stop(self):
        interrupt(self.proc)


def delays(msg, rgb, cands, n: int) -> list[tuple]:
    """(where, node URI, recognize_image ms, transport-only ms, fixation -> labels ms) for a node at 127.0.0.2 and
    one at localhost. Transport only: the same request with a box outside the image, which the node refuses before
    any forward pass (the whole image still travels and is decoded)."""
    import rosgraph
    import rospy
    from sensor_msgs.msg import RegionOfInterest

    from apes_common.ros_msgs import image_msg
    from attentive_robot.msg import Fixation
    from object_recognition.msg import LabelledCandidateArray
    from object_recognition.srv import RecognizeImage

    port = free_port()
    os.environ["ROS_MASTER_URI"] = f"http://localhost:{port}"
    os.environ.pop("ROS_IP", None)
    os.environ["ROS_HOSTNAME"] = "localhost"
    core = subprocess.Popen(["roscore", "-p", str(port)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rows = []
    try:
        master = rosgraph.Master("/measure_recognition_link")
        deadline = time.time() + 30
        while not master.is_online():
            if time.time() > deadline or core.poll() is not None:
                raise RuntimeError("roscore did not start")
            time.sleep(0.2)
        rospy.init_node("measure_recognition_link", disable_signals=True)
        rois = [RegionOfInterest(x_offset=x, y_offset=y, width=w, height=h) for (x, y, w, h), _, _ in cands]
        image = image_msg(rgb, "rgb8")
        outside = [RegionOfInterest(x_offset=10 * rgb.shape[1], y_offset=0, width=8, height=8)]
        for where, ns, ip in (("127.0.0.2, another address", "far", "127.0.0.2"), ("localhost", "near", None)):
            node = Recogniser(ns, ip)
            try:
                rospy.wait_for_service(f"/{ns}/recognize_image", timeout=60)
                uri = master.lookupNode(f"/{ns}/recognizer")
                srv = rospy.ServiceProxy(f"/{ns}/recognize_image", RecognizeImage, persistent=False)
                for _ in range(2):  # warm-up: the first forward passes
                    srv(image, rois)
                call_ms = median_ms(lambda srv=srv: srv(image, rois), n)
                assert not srv(image, outside).success
                transport_ms = median_ms(lambda srv=srv: srv(image, outside), n)

                got = threading.Event()
                sub = rospy.Subscriber(f"/{ns}/recognition/labelled_candidates", LabelledCandidateArray,
                                       lambda _m, got=got: got.set())  # fmt: skip
                pub = rospy.Publisher(f"/{ns}/exploration/fixation", Fixation, queue_size=1)
                deadline = time.time() + 20
                while (pub.get_num_connections() == 0 or sub.get_num_connections() == 0) and time.time() < deadline:
                    time.sleep(0.05)
                times = []
                for k in range(n + 1):
                    got.clear()
                    msg.index = k
                    t0 = time.perf_counter()
                    pub.publish(msg)
                    if not got.wait(30):
                        raise RuntimeError(f"no labelled candidates from /{ns}/recognizer")
                    times.append(time.perf_counter() - t0)
                sub.unregister()
                pub.unregister()
                rows.append((where, uri, call_ms, transport_ms, 1000 * statistics.median(times[1:])))
            finally:
                node.stop()
    finally:
        rospy.signal_shutdown("done")
        interrupt(core, timeout_s=15.0)
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="lab")
    ap.add_argument("--calls", type=int, default=10, help="calls per median")
    ap.add_argument("--no-delays", action="store_true", help="sizes and compression only (no roscore, no node)")
    args = ap.parse_args()

    from object_recognition.recognizer import Recognizer

    msg, rgb, cands = sim_fixation(args.scene)
    recognizer = Recognizer()
    h, w = rgb.shape[:2]
    print(f"simulated fixation: scene {args.scene}, {w}x{h} rgb8, {len(cands)} candidates with masks")
    sz = sizes(msg, rgb, cands, recognizer)
    print("\nbytes on the network per fixation (serialized message + 4-byte TCPROS length):")
    for name, n in sz.items():
        print(f"  {name:28s} {n:9d} B  ({n / 1e6:.3f} MB)")
    print("  link time of the fixation: " + ", ".join(f"{8 * sz['fixation'] / (r * 1e3):.1f} ms at {r} Mbit/s"
                                                      for r in LINK_MBIT))  # fmt: skip

    local_ms = median_ms(lambda: recognizer.recognize(rgb, [b for b, _, _ in cands], None), args.calls)
    print(f"\nrecogniser in this process ({len(cands)} candidates): {local_ms:.1f} ms median")

    print("\ncompressed image (cv2.imencode of the 640x480 image; labels: of the decoded image vs the raw one):")
    print(f"  {'':12s} {'bytes':>9s} {'ratio':>6s} {'encode':>9s} {'decode':>9s}  labels changed, max dp")
    raw = sz["image"]
    for name, n, enc, dec, changed, dp in compression(rgb, cands, recognizer, args.calls):
        print(f"  {name:12s} {n:9d} {raw / n:6.1f} {enc:7.2f}ms {dec:7.2f}ms  {changed}/{len(cands)}, {dp:.3f}")
        saved = ", ".join(f"{8 * (raw - n) / (r * 1e3):.1f} ms at {r} Mbit/s" for r in LINK_MBIT)
        print(f"  {'':12s} link time saved: {saved}; costs {enc + dec:.1f} ms")

    if not args.no_delays:
        print(f"\nfixation-to-labels delay, median of {args.calls} (loopback: no link time):")
        for where, uri, call_ms, transport_ms, topic_ms in delays(msg, rgb, cands, args.calls):
            print(f"  node at {where} ({uri}):")
            print(f"    recognize_image round trip {call_ms:6.1f} ms (of it transport only: {transport_ms:.1f} ms)")
            print(f"    fixation published -> labelled candidates received {topic_ms:6.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
