#!/usr/bin/env python3
# Copyright 2026 visionpf_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Camera-image transport across processes.

Frames delivered and latency, per encoding and QoS, with and without config/fastdds_shm.xml
(FASTRTPS_DEFAULT_PROFILES_FILE).

    export ROS_DOMAIN_ID=12 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    .venv/bin/python bench/bench_image_transport.py

Each case runs a publisher and a subscriber in two fresh processes (same QoS on both ends;
"mixed": reliable publisher as sim_node's, best-effort subscriber),
sends --frames 640x480 frames at --rate Hz stamped with the wall clock, and reports the
fraction received and the one-way latency (receive time - stamp).

``--codec`` measures instead what a compressed image costs per frame (no DDS): encode and
decode (``visionpf_ros.core.vision.image_codec``) and the recorder's CDR Image ->
CompressedImage conversion, png and jpeg, on the paper's rendered 640x480 frames (mono8 camera,
bgr8 as the detector's debug image), with the payload size and a 30 s case's bag size
(10 frames/s, both streams):

    .venv/bin/python bench/bench_image_transport.py --codec
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
PROFILE = REPO / "config" / "fastdds_shm.xml"


def _qos(reliability: str, depth: int, role: str = "sub"):
    """'mixed' = a reliable publisher (like sim_node) and a best-effort subscriber."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    if reliability == "mixed":
        reliability = "reliable" if role == "pub" else "best_effort"

    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliability == "reliable"
                      else ReliabilityPolicy.BEST_EFFORT)


def run_publisher(args: argparse.Namespace) -> None:
    import numpy as np
    import rclpy
    from sensor_msgs.msg import Image

    rclpy.init()
    try:
        node = rclpy.create_node("bench_image_pub")
        pub = node.create_publisher(Image, "/bench/image_raw", _qos(args.qos, args.depth, "pub"))
        channels = 1 if args.encoding == "mono8" else 3
        rng = np.random.default_rng(0)
        frame = rng.integers(0, 256, (480, 640 * channels), dtype=np.uint8).tobytes()
        deadline = time.monotonic() + 10.0
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        time.sleep(1.0)  # let discovery settle in both directions
        period = 1.0 / args.rate
        t_next = time.monotonic()
        for i in range(args.frames):
            msg = Image(height=480, width=640, encoding=args.encoding, step=640 * channels)
            msg.header.frame_id = str(i)
            now = time.time_ns()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 1_000_000_000)
            msg.data = frame
            pub.publish(msg)
            t_next += period
            rclpy.spin_once(node, timeout_sec=max(0.0, t_next - time.monotonic()))
        time.sleep(1.0)
    finally:
        rclpy.try_shutdown()


def run_subscriber(args: argparse.Namespace) -> None:
    import rclpy
    from sensor_msgs.msg import Image

    latencies: list[float] = []
    complete = [0]
    last = [time.monotonic()]
    expected = 480 * 640 * (1 if args.encoding == "mono8" else 3)

    def on_image(msg: Image) -> None:
        now = time.time_ns()
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        latencies.append((now - stamp) * 1e-6)
        complete[0] += len(msg.data) == expected
        last[0] = time.monotonic()

    rclpy.init()
    try:
        node = rclpy.create_node("bench_image_sub")
        node.create_subscription(Image, "/bench/image_raw", on_image, _qos(args.qos, args.depth))
        start = time.monotonic()
        while True:
            rclpy.spin_once(node, timeout_sec=0.05)
            idle = time.monotonic() - last[0]
            if (latencies and idle > 2.5) or (not latencies and time.monotonic() - start > 20.0):
                break
    finally:
        rclpy.try_shutdown()
    latencies.sort()
    n = len(latencies)
    print(json.dumps({"received": n, "complete": complete[0],
                      "median_ms": latencies[n // 2] if n else None,
                      "p99_ms": latencies[min(n - 1, int(0.99 * n))] if n else None}))


def run_case(encoding: str, qos: str, profile: bool, frames: int, rate: float, depth: int) -> dict:
    env = dict(os.environ)
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    if profile:
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(PROFILE)
    common = [sys.executable, __file__, "--encoding", encoding, "--qos", qos, "--frames",
              str(frames),
              "--rate", str(rate), "--depth", str(depth)]
    sub = subprocess.Popen(common + ["--role", "sub"], env=env, stdout=subprocess.PIPE, text=True)
    time.sleep(0.5)
    pub = subprocess.Popen(common + ["--role", "pub"], env=env)
    pub.wait(timeout=120)
    out, _ = sub.communicate(timeout=60)
    result = json.loads(out.strip().splitlines()[-1])
    result.update(encoding=encoding, qos=qos, profile=profile, sent=frames)
    return result


def run_codec(repeats: int) -> None:
    """Per-frame cost and size of each compressed format, on the paper's frames."""
    import statistics

    import numpy as np
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Image

    sys.path.insert(0, str(REPO))
    from sim_node.render import FloorAppearance, FloorRenderer
    from visionpf_ros.core.geometry.camera import CameraIntrinsics, CameraMount, GroundLine
    from visionpf_ros.core.vision import image_codec
    from visionpf_ros.recording.image_compression import compress_image_cdr

    intrinsics = CameraIntrinsics(640, 480, 160.0, 160.0, 319.5, 239.5)
    line = GroundLine.from_slope_intercept(1.0, 0.0)
    poses = [(0.1 * i, -0.5 + 0.05 * i, 0.3 + 0.02 * i) for i in range(repeats)]
    print(f"{repeats} rendered 640x480 frames of the paper's floor (noise_sigma 3), "
          f"median per frame; bag MB = both streams x 300 frames (30 s at 10 Hz)")
    print(f"{'encoding':8} {'format':10} {'encode ms':>9} {'decode ms':>9} {'record ms':>9} "
          f"{'KiB':>6} {'max err':>7}")
    sizes: dict[str, float] = {}
    import cv2

    renderer = FloorRenderer(intrinsics, CameraMount(height=1.0), line, FloorAppearance())
    grey = [renderer.render(*pose) for pose in poses]
    for encoding in ("mono8", "bgr8"):
        # bgr8: the debug image, the grey frame with the detected line drawn in red
        frames = grey if encoding == "mono8" else [
            cv2.line(cv2.cvtColor(g, cv2.COLOR_GRAY2BGR), (0, 400), (300, 0), (0, 0, 255), 3)
            for g in grey]
        step = 640 * (1 if encoding == "mono8" else 3)
        cdrs = [serialize_message(Image(height=480, width=640, encoding=encoding, step=step,
                                        data=f.tobytes())) for f in frames]
        for fmt, options in (("png", {}), ("jpeg", {"jpeg_quality": 95}),
                             ("jpeg", {"jpeg_quality": 80}), ("jpeg", {"jpeg_quality": 35})):
            enc, dec, rec, size, err = [], [], [], [], 0
            for frame, cdr in zip(frames, cdrs):
                t = time.perf_counter()
                out_format, data = image_codec.encode(frame.tobytes(), 640, 480, step, encoding,
                                                      fmt, **options)
                enc.append(time.perf_counter() - t)
                t = time.perf_counter()
                raw = image_codec.decode(out_format, data)
                dec.append(time.perf_counter() - t)
                t = time.perf_counter()
                compress_image_cdr(cdr, fmt, options.get("jpeg_quality", 80))
                rec.append(time.perf_counter() - t)
                size.append(len(data))
                err = max(err, int(np.abs(np.frombuffer(raw.data, np.uint8).astype(int)
                                          - frame.reshape(-1)).max()))
            label = fmt + (f" q{options['jpeg_quality']}" if options else "")
            sizes[(label, encoding)] = statistics.mean(size)
            print(f"{encoding:8} {label:10} {1e3 * statistics.median(enc):9.2f} "
                  f"{1e3 * statistics.median(dec):9.2f} {1e3 * statistics.median(rec):9.2f} "
                  f"{statistics.mean(size) / 1024:6.0f} {err:7d}", flush=True)
    raw_mb = 300 * (640 * 480 * 4) / 1e6
    print(f"raw: {640 * 480 / 1024:.0f} + {640 * 480 * 3 / 1024:.0f} KiB a frame pair, "
          f"{raw_mb:.0f} MB a case before zstd")
    for label in dict.fromkeys(k[0] for k in sizes):
        pair = sizes[(label, "mono8")] + sizes[(label, "bgr8")]
        print(f"{label:10} images of a 30 s case: {300 * pair / 1e6:6.1f} MB")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--role", choices=("driver", "pub", "sub"), default="driver")
    parser.add_argument("--encoding", default="mono8")
    parser.add_argument("--qos", default="reliable")
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--rate", type=float, default=10.0,
                        help="frames per second (the sim's camera: 10)")
    parser.add_argument("--depth", type=int, default=5)
    parser.add_argument("--codec", action="store_true",
                        help="measure compressed-image encode/decode costs and sizes instead")
    parser.add_argument("--repeats", type=int, default=20, help="frames per --codec case")
    args = parser.parse_args()
    if args.codec:
        run_codec(args.repeats)
        return 0
    if args.role == "pub":
        run_publisher(args)
        return 0
    if args.role == "sub":
        run_subscriber(args)
        return 0
    print(f"RMW {os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp (default)')}, "
          f"{args.frames} frames 640x480 at {args.rate} Hz, depth {args.depth}, "
          f"domain {os.environ.get('ROS_DOMAIN_ID')}")
    print(f"{'encoding':8} {'qos':11} {'profile':8} {'received':>9} {'complete':>9} "
          f"{'median ms':>10} {'p99 ms':>8}")
    for profile in (False, True):
        for encoding in ("mono8", "rgb8"):
            for qos in ("best_effort", "mixed", "reliable"):
                r = run_case(encoding, qos, profile, args.frames, args.rate, args.depth)
                med = f"{r['median_ms']:.2f}" if r["median_ms"] is not None else "-"
                p99 = f"{r['p99_ms']:.2f}" if r["p99_ms"] is not None else "-"
                print(f"{encoding:8} {qos:11} {'shm 8MB' if profile else 'default':8} "
                      f"{r['received']:>5}/{r['sent']:<3} {r['complete']:>9} {med:>10} {p99:>8}",
                      flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
