# Copyright 2026 The dftc_ros authors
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
Soak: the closed loop in realtime mode at 100 Hz for a long run (not part of CI).

Starts the three nodes as processes (realtime plant, isolated domain), records
from a probe node: the odometry inter-arrival times (a missed deadline = a gap above
``tolerance`` × Δt), the per-sample latency from odometry to the answering force as seen by
the probe, and each node's resident memory every 10 s. Writes the figures into the "Soak"
section of docs/reliability.md.

    python bench/soak.py --minutes 10          # the issue's run: 10 min at 100 Hz
    python bench/soak.py --minutes 0.5 --no-doc
"""

import argparse
import os
from pathlib import Path
import sys
import threading
import time

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from dftc_ros.sim.domain import free_domain_id  # noqa: E402 - after the path, before rclpy

# a domain no participant here uses now (a random one meets another run once in 90 draws)
os.environ.setdefault('ROS_DOMAIN_ID', str(free_domain_id()))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'


def rss_kib(pid):
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1])
    return 0


def percentile(values, q):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))] if ordered else float('nan')


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--minutes', type=float, default=10.0)
    ap.add_argument('--tolerance', type=float, default=1.5,
                    help='an inter-arrival above tolerance × Δt counts as a missed deadline')
    ap.add_argument('--no-doc', action='store_true', help='print only')
    args = ap.parse_args(argv)

    from dftc_ros.config import NODES
    from dftc_ros.ros import conversions as cv
    from dftc_ros.ros import qos
    from dftc_ros.sim.orchestrate import NodeProcess
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    dt = 0.01
    config = str(REPO / 'config' / 'enu_helix.yaml')
    out = Path('/tmp/dftc_soak')
    out.mkdir(exist_ok=True)
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    extra = {name: [] for name in NODES}
    extra['lgvi_plant'] = ['-p', 'mode:=realtime', '-p', 't_final:=0.0']
    procs = [NodeProcess(name, ['--ros-args', '--params-file', config, *extra[name]],
                         out / f'{name}.log', env) for name in extra]
    rclpy.init()
    node = rclpy.create_node('dftc_soak_probe')
    arrivals, odom_at, latency = [], {}, []
    lock = threading.Lock()

    def on_odom(msg):
        now = time.monotonic()
        with lock:
            arrivals.append(now)
            odom_at[cv.from_time(msg.header.stamp)] = now

    def on_force(msg):
        now = time.monotonic()
        with lock:
            sent = odom_at.pop(cv.from_time(msg.header.stamp), None)
            if sent is not None:
                latency.append(now - sent)

    node.create_subscription(Odometry, '/odom', on_odom, qos.RECORDER)
    node.create_subscription(WrenchStamped, '/force_setpoint', on_force, qos.RECORDER)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    memory = {p.name: [] for p in procs}
    try:
        deadline = time.monotonic() + 30
        while not arrivals and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(5.0)  # past start-up
        with lock:
            arrivals.clear()
            latency.clear()
        start = time.monotonic()
        end = start + args.minutes * 60
        while time.monotonic() < end:
            for p in procs:
                if p.exited() is not None:
                    raise SystemExit(f'{p.name} died during the soak:\n{p.tail()}')
                memory[p.name].append(rss_kib(p.proc.pid))
            time.sleep(min(10.0, max(0.0, end - time.monotonic())))
        for p in procs:
            memory[p.name].append(rss_kib(p.proc.pid))
    finally:
        for p in procs:
            p.stop()
        executor.shutdown()
        spinner.join(5)
        node.destroy_node()
        rclpy.try_shutdown()
    with lock:
        gaps = [b - a for a, b in zip(arrivals, arrivals[1:])]
        lat = list(latency)
    missed = sum(g > args.tolerance * dt for g in gaps)
    lines = [
        f'Command: `python bench/soak.py --minutes {args.minutes:g}` '
        f'({time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}); realtime plant at '
        f'{1 / dt:g} Hz, `config/enu_helix.yaml`, probe in a fourth process.',
        '',
        '| figure | value |', '|---|---|',
        f'| duration | {args.minutes:g} min, {len(arrivals)} odometry samples |',
        f'| odometry inter-arrival p50 / p99 / max | {percentile(gaps, .5) * 1e3:.2f} / '
        f'{percentile(gaps, .99) * 1e3:.2f} / {max(gaps, default=0) * 1e3:.2f} ms |',
        f'| missed deadlines (gap > {args.tolerance:g} Δt) | {missed} '
        f'({100 * missed / max(len(gaps), 1):.3f} %) |',
        f'| odometry → force, as seen by the probe, p50 / p99 / max | '
        f'{percentile(lat, .5) * 1e3:.2f} / {percentile(lat, .99) * 1e3:.2f} / '
        f'{max(lat, default=0) * 1e3:.2f} ms |',
        f'| forces answered | {len(lat)} of {len(arrivals)} samples |',
    ]
    for name, values in memory.items():
        growth = values[-1] - values[0] if values else 0
        lines.append(f'| {name} resident memory start / end / max | {values[0] / 1024:.1f} / '
                     f'{values[-1] / 1024:.1f} / {max(values) / 1024:.1f} MiB '
                     f'(growth {growth / 1024:+.1f} MiB) |')
    bound = 5.0  # MiB
    grew = [n for n, v in memory.items() if v and (v[-1] - v[0]) / 1024 > bound]
    lines += ['', f'Bound: no node grows by more than {bound:g} MiB over the run: '
              + ('met.' if not grew else f'NOT met by {", ".join(grew)}.')]
    text = '\n'.join(lines)
    print(text)
    if not args.no_doc:
        doc = REPO / 'docs' / 'reliability.md'
        body = doc.read_text()
        begin, end_marker = '<!-- soak:begin -->', '<!-- soak:end -->'
        section = f'{begin}\n## Soak\n\n{text}\n{end_marker}'
        if begin in body:
            head, rest = body.split(begin)
            body = head + section + rest.split(end_marker, 1)[1]
        else:
            marker = '<!-- fault-matrix'
            head, rest = body.split(marker, 1) if marker in body else (body, '')
            body = head + section + '\n\n' + (marker + rest if rest else '')
        doc.write_text(body)
    return 0 if not grew else 1


if __name__ == '__main__':
    sys.path.insert(0, str(REPO))
    sys.exit(main())
