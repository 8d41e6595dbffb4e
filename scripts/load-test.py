#!/usr/bin/env python3
"""Bounded load test of `POST /v1/evaluate` on loopback: requests/s and latency percentiles.

Sends a fixed number of evaluate requests (default 400) from a few client threads (default 8), each on its own
keep-alive connection, stops after the count or the time limit (default 60 s), whichever comes first, checks that
every answer is 200 and byte-identical to the first, and prints requests/s, p50/p90/p99/max latency.

Loopback only: the target host must resolve to 127.0.0.0/8 or ::1, or the script refuses to run.

    # against a running service
    python3 scripts/load-test.py --url http://127.0.0.1:8080
    # or let the script start one on a free port and stop it (SIGTERM) afterwards
    python3 scripts/load-test.py --spawn "target/release/muplace serve --addr 127.0.0.1:{port}"

Standard library only.
"""

from __future__ import annotations

import argparse
import http.client
import ipaddress
import json
import os
import shlex
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.parse
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAX_REQUESTS = 20_000
MAX_CONCURRENCY = 64
MAX_SECONDS = 300.0


def loopback_only(host: str) -> None:
    """Refuse any host that does not resolve to a loopback address only."""
    try:
        infos = socket.getaddrinfo(host, None)
    except socket.gaierror as e:
        sys.exit(f"load-test: cannot resolve {host!r}: {e}")
    for info in infos:
        address = ipaddress.ip_address(info[4][0])
        if not address.is_loopback:
            sys.exit(f"load-test: {host!r} resolves to {address}, which is not loopback; this script only loads 127.0.0.0/8 or ::1")


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_healthy(host: str, port: int, timeout: float) -> None:
    start = time.monotonic()
    while time.monotonic() - start < timeout:
        try:
            c = http.client.HTTPConnection(host, port, timeout=2)
            c.request("GET", "/healthz")
            if c.getresponse().status == 200:
                return
        except OSError:
            time.sleep(0.1)
    sys.exit(f"load-test: the service on {host}:{port} did not become healthy within {timeout} s")


def percentile(sorted_values: list[float], q: float) -> float:
    if not sorted_values:
        return float("nan")
    k = min(len(sorted_values) - 1, max(0, int(round(q * (len(sorted_values) - 1)))))
    return sorted_values[k]


def run(host: str, port: int, path: str, body: bytes, content_type: str, requests: int, concurrency: int,
        seconds: float) -> dict:
    deadline = time.monotonic() + seconds
    counter = iter(range(requests))
    lock = threading.Lock()
    latencies: list[float] = []
    failures: list[str] = []
    reference: list[bytes] = []

    def worker() -> None:
        conn = http.client.HTTPConnection(host, port, timeout=60)
        while time.monotonic() < deadline:
            with lock:
                if next(counter, None) is None:
                    break
            t0 = time.perf_counter()
            try:
                conn.request("POST", path, body=body, headers={"Content-Type": content_type})
                response = conn.getresponse()
                data = response.read()
                status = response.status
            except (OSError, http.client.HTTPException) as e:
                conn.close()
                conn = http.client.HTTPConnection(host, port, timeout=60)
                with lock:
                    failures.append(f"connection: {e}")
                continue
            elapsed = time.perf_counter() - t0
            with lock:
                if status != 200:
                    failures.append(f"HTTP {status}: {data[:200]!r}")
                    continue
                if not reference:
                    reference.append(data)
                elif data != reference[0]:
                    failures.append("an answer differs from the first one")
                    continue
                latencies.append(elapsed)
        conn.close()

    start = time.perf_counter()
    threads = [threading.Thread(target=worker) for _ in range(concurrency)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    wall = time.perf_counter() - start
    latencies.sort()
    ok = len(latencies)
    return {
        "endpoint": path,
        "requests_ok": ok,
        "failures": len(failures),
        "first_failures": failures[:5],
        "concurrency": concurrency,
        "seconds": round(wall, 3),
        "requests_per_s": round(ok / wall, 1) if wall > 0 else None,
        "latency_ms": {
            "mean": round(1000 * sum(latencies) / ok, 2) if ok else None,
            "p50": round(1000 * percentile(latencies, 0.50), 2),
            "p90": round(1000 * percentile(latencies, 0.90), 2),
            "p99": round(1000 * percentile(latencies, 0.99), 2),
            "max": round(1000 * latencies[-1], 2) if ok else None,
        },
        "answer_bytes": len(reference[0]) if reference else 0,
        "samples": json.loads(reference[0]).get("samples") if reference else None,
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--url", default="http://127.0.0.1:8080", help="the service (loopback only)")
    p.add_argument("--spawn", metavar="CMD", help="start the service with CMD ({port} is replaced by a free port) "
                   "and stop it with SIGTERM afterwards; --url is then ignored")
    p.add_argument("--spec", default=str(ROOT / "examples" / "shoulder.toml"), help="the spec to evaluate (TOML)")
    p.add_argument("--query", default="", help="query string for /v1/evaluate, e.g. resolution=4")
    p.add_argument("--requests", type=int, default=400, help=f"requests in all (at most {MAX_REQUESTS})")
    p.add_argument("--concurrency", type=int, default=8, help=f"client threads (at most {MAX_CONCURRENCY})")
    p.add_argument("--seconds", type=float, default=60.0, help=f"time limit (at most {MAX_SECONDS:.0f} s)")
    p.add_argument("--warmup", type=int, default=10, help="requests sent first and not counted")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    a = p.parse_args()
    if not (1 <= a.requests <= MAX_REQUESTS and 1 <= a.concurrency <= MAX_CONCURRENCY and 0 < a.seconds <= MAX_SECONDS):
        sys.exit(f"load-test: --requests in [1, {MAX_REQUESTS}], --concurrency in [1, {MAX_CONCURRENCY}], "
                 f"--seconds in (0, {MAX_SECONDS:.0f}]")
    body = Path(a.spec).read_bytes()
    path = "/v1/evaluate" + (f"?{a.query}" if a.query else "")
    server = None
    if a.spawn:
        host, port = "127.0.0.1", free_port()
        server = subprocess.Popen(shlex.split(a.spawn.replace("{port}", str(port))), cwd=ROOT,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    else:
        url = urllib.parse.urlsplit(a.url)
        if url.scheme != "http" or not url.hostname:
            sys.exit("load-test: --url must be http://HOST:PORT")
        host, port = url.hostname, url.port or 80
    loopback_only(host)
    try:
        wait_healthy(host, port, 30.0)
        if a.warmup:
            run(host, port, path, body, "application/toml", a.warmup, 1, 30.0)
        result = run(host, port, path, body, "application/toml", a.requests, a.concurrency, a.seconds)
        result["spec"] = os.path.relpath(a.spec, ROOT)
        result["cpus"] = os.cpu_count()
    finally:
        if server is not None:
            server.send_signal(signal.SIGTERM)
            try:
                server.wait(timeout=30)
            except subprocess.TimeoutExpired:
                server.kill()
    if a.json:
        print(json.dumps(result, indent=2))
    else:
        lat = result["latency_ms"]
        print(f"{result['requests_ok']} × POST {path} ({result['spec']}, {result['samples']} samples), "
              f"{result['concurrency']} connections, {result['seconds']} s: {result['requests_per_s']} requests/s; "
              f"latency p50 {lat['p50']} ms, p90 {lat['p90']} ms, p99 {lat['p99']} ms, max {lat['max']} ms; "
              f"{result['failures']} failures")
        for f in result["first_failures"]:
            print("  failure:", f)
    return 1 if result["failures"] else 0


if __name__ == "__main__":
    sys.exit(main())
