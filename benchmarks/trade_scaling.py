"""Trade scaling: the same 8-point trade of short campaigns on 1 and on 2 local workers.

Prints both wall times and the speed-up (target >= 1.8 on a 2-core machine), and checks that the
two tables are the same apart from timing.  It also prints how many points were in flight on
average (sum of point wall times / trade wall time) and the mean point wall and CPU time: with 2
workers the first should be near 2 and the point times equal to the 1-worker ones; a point wall
time well above its CPU time means the cores were busy with other work (see the load average).
The fork server (which imports the campaign code once) is started before either timing, so both
runs pay only the forking of their workers.

Run: ``.venv/bin/python benchmarks/trade_scaling.py``
"""

from __future__ import annotations

import os
import tempfile
import time

from runs.trade.run import local_executor, parse_spec, run_trade
from runs.trade.table import TIMING

SPEC = {
    # Short campaigns: the default study stopped after 2 iterations (120 s white noise, 240 s
    # chirp), about 1.5 s of wall time each.
    "overrides": {"identification": {"max_iterations": 2}},
    "axis": [
        {"path": "spacecraft.wheels[0].momentum_capacity", "values": [0.02, 0.05]},
        {"path": "spacecraft.wheels[0].torque_limit",
         "range": {"start": 0.002, "stop": 0.01, "num": 4, "scale": "log"}},
    ],
}


def timed_trade(workers: int) -> tuple[float, list[dict[str, str]]]:
    """Wall time of the whole trade on ``workers`` processes, and its table."""
    spec = parse_spec(SPEC)
    with tempfile.TemporaryDirectory() as out:
        started = time.perf_counter()
        result = run_trade(spec, out, workers=workers)
        return time.perf_counter() - started, result.rows


def main() -> None:
    """Run the trade on 1 and 2 workers and print the times and the speed-up."""
    with local_executor(1) as pool:  # start the fork server outside the timings
        pool.submit(os.getpid).result()
    one, rows_one = timed_trade(1)
    two, rows_two = timed_trade(2)
    untimed = [[{k: v for k, v in r.items() if k not in TIMING} for r in rows]
               for rows in (rows_one, rows_two)]
    ok = sum(r["status"] == "ok" for r in rows_one)
    print(f"8-point trade ({ok} ok), 2-iteration default campaigns, {os.cpu_count()} cores")
    print(f"1 worker : {one:7.2f} s wall")
    print(f"2 workers: {two:7.2f} s wall")
    print(f"speed-up : {one / two:7.2f} x   (target >= 1.8)")
    for workers, wall, rows in ((1, one, rows_one), (2, two, rows_two)):
        busy = sum(float(r["wall_seconds"]) for r in rows)
        cpu = sum(float(r["cpu_seconds"]) for r in rows)
        print(f"{workers} worker(s): points in flight on average {busy / wall:.2f}, "
              f"mean point wall {busy / len(rows):.2f} s, CPU {cpu / len(rows):.2f} s")
    print(f"tables identical apart from timing: {untimed[0] == untimed[1]}")
    print(f"load average during the run: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
