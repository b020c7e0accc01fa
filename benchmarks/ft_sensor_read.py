"""What reading an F/T sensor costs a control step: `NetFTSensor.read` against the loopback emulator.

Prints JSON: the time of one read (median, 99th percentile, max, in microseconds) while the emulator
streams at 1 kHz and the driver's receiver thread takes every datagram; the goal is well under 1 ms.

    python benchmarks/ft_sensor_read.py [--reads 20000]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from force_adapter_bench.machine import describe
from lerobot_robot_ft import NetFTConfig, NetFTEmulator, NetFTSensor


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--reads", type=int, default=20_000)
    args = parser.parse_args()
    with NetFTEmulator(lambda t: (0.0, 0.0, -5.0, 0.0, 0.0, 0.0), rate_hz=1000) as device:
        sensor = NetFTSensor(NetFTConfig(host=device.host, port=device.port))
        sensor.connect()
        times = np.empty(args.reads)
        for i in range(args.reads):
            start = time.perf_counter()
            sensor.read()
            times[i] = time.perf_counter() - start
            time.sleep(0.0002)  # a control loop does other work between reads
        received, lost = sensor.received, sensor.lost
        sensor.disconnect()
    us = times * 1e6
    print(json.dumps({
        "reads": args.reads, "read_us": {"median": float(np.median(us)), "p99": float(np.percentile(us, 99)),
                                         "max": float(us.max())},
        "records_received": received, "records_lost": lost, "stream_hz": 1000, "hardware": describe(threads=1),
    }, indent=2))  # fmt: skip


if __name__ == "__main__":
    main()
