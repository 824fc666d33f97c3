#!/usr/bin/python3
"""Load test of `fmloc serve` on loopback, bounded in count and time (it stops by itself).

CLIENTS clients each stream FRAMES frames (the test photos in a fixed cycle) into a trajectory of
their own (--filter hmm), in parallel, each frame with its seq. Every answer must equal what
`fmloc localize --filter hmm --online` writes for the same frame list: the answers are converted
to RESULTS.csv rows and compared field by field with the command's file. Then the same with the
server deliberately overfull (--workers 2 --queue 0, 2 x CLIENTS clients): requests get 503, the
clients retry them with the same seq, and each trajectory must still hold every frame once, in
order, with the same answers. It prints p50/p99 latency of 1 client and of CLIENTS clients, the
503 count, and the server's resident memory after the load against the model's fp32 weights plus
the map plus 100 MB. Exits 1 on any error or difference.

    bench/serve_load.py [--clients 4] [--frames 200] [--cli build/fmloc] [--deadline 240]

The model is tiny-a (random weights) of ../shared/testdata/clip, the map one of the test photos.
"""
import argparse
import csv
import json
import os
import pathlib
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "examples" / "python"))
from office_of_test_photos import REFERENCE_PHOTOS, QUERY_PHOTOS, write_office  # noqa: E402

SHARED = pathlib.Path(os.environ.get("FMLOC_SHARED_DIR", REPO.parent / "shared"))
TOKEN = "load-test-token"
RESULTS_FIELDS = ["query", "rank", "reference", "score", "s_obj", "s_room", "room", "objects",
                  "tx", "ty", "tz", "qx", "qy", "qz", "qw"]


class Server:
    """fmloc serve on 127.0.0.1:0; stop() sends SIGTERM and checks the exit status 0."""

    def __init__(self, cli, folder, map_file, *flags):
        self.err = folder / f"serve-{time.monotonic_ns()}.err"
        with open(self.err, "w") as err:
            self.process = subprocess.Popen([cli, "serve", "--map", map_file, "--listen", "127.0.0.1:0",
                                             "--token-file", folder / "token", *flags], stderr=err)
        for _ in range(3000):
            found = re.search(r"listening on (http://127\.0\.0\.1:\d+)/", self.err.read_text())
            if found:
                self.url = found.group(1)
                return
            if self.process.poll() is not None:
                break
            time.sleep(0.02)
        self.stop()
        raise SystemExit("fmloc serve did not start: " + self.err.read_text())

    def resident_mb(self):
        status = pathlib.Path(f"/proc/{self.process.pid}/status").read_text()
        return int(re.search(r"VmRSS:\s+(\d+) kB", status).group(1)) / 1024

    def stop(self):
        self.process.send_signal(signal.SIGTERM)
        try:
            code = self.process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.process.kill()
            code = "killed"
        if code != 0:
            raise SystemExit(f"fmloc serve exited {code}: " + self.err.read_text())


def request(url, method, path, body=None, content_type=None):
    """(status, parsed JSON or None, seconds); 503 is returned, not raised."""
    headers = {"Authorization": "Bearer " + TOKEN}
    if content_type:
        headers["Content-Type"] = content_type
    start = time.perf_counter()
    try:
        with urllib.request.urlopen(urllib.request.Request(url + path, data=body, method=method, headers=headers),
                                    timeout=60) as answer:
            data = answer.read()
            return answer.status, json.loads(data) if data else None, time.perf_counter() - start
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read() or b"null"), time.perf_counter() - start


def retrying(out, deadline, *args):
    """request() until it is not a 503 (counted in out["busy"]) or the deadline passes."""
    while True:
        status, answer, seconds = request(*args)
        if status != 503 or time.monotonic() > deadline:
            return status, answer, seconds
        out["busy"] += 1
        time.sleep(0.01)


def stream(url, frames, deadline, out):
    """One client: a trajectory, every frame with its seq (a 503 retried with the same seq)."""
    status, answer, _ = retrying(out, deadline, url, "POST", "/v1/trajectories",
                                 json.dumps({"filter": "hmm"}).encode(), "application/json")
    if status != 201:
        out["errors"].append(f"POST /v1/trajectories: {status} {answer}")
        return
    tid = answer["id"]
    for seq, (_, data, kind) in enumerate(frames):
        status, answer, seconds = retrying(out, deadline, url, "POST", f"/v1/trajectories/{tid}/frames?seq={seq}",
                                           data, kind)
        if status != 200:
            out["errors"].append(f"frame {seq}: {status} {answer}")
            return
        out["latencies"].append(seconds)
        out["answers"].append(answer)
    status, whole, _ = retrying(out, deadline, url, "GET", f"/v1/trajectories/{tid}")
    out["stored"] = whole["frames"] if status == 200 else None


def result_rows(name, answer):
    """RESULTS.csv rows of one answer, as fmloc's result_rows makes them (unknown: one row)."""
    objects = ";".join(f"{o['label']}:{o['score']}" for o in answer["objects"])
    if not answer["matches"]:
        return [[name, "1", "unknown", 0, 0, 0, answer["room"], objects] + [""] * 7]
    rows = []
    for rank, m in enumerate(answer["matches"], 1):
        pose = (m["pose"]["t"] + m["pose"]["q"]) if m["pose"] else [""] * 7
        rows.append([name, str(rank), m["reference"], m["score"], m["s_obj"], m["s_room"], answer["room"], objects] + pose)
    return rows


def same_rows(served, expected):
    """Field by field; numbers compared as the doubles they print."""
    if len(served) != len(expected):
        return f"{len(served)} rows against {len(expected)}"
    for i, (a, b) in enumerate(zip(served, expected)):
        for field, x, y in zip(RESULTS_FIELDS, a, b):
            if field == "objects":
                xs = [(p.rsplit(":", 1)[0], float(p.rsplit(":", 1)[1])) for p in str(x).split(";") if p]
                ys = [(p.rsplit(":", 1)[0], float(p.rsplit(":", 1)[1])) for p in str(y).split(";") if p]
                ok = [l for l, _ in xs] == [l for l, _ in ys] and all(abs(s - t) <= 1e-6 * max(1, abs(t))
                                                                      for (_, s), (_, t) in zip(xs, ys))
            elif isinstance(x, (int, float)):
                ok = y != "" and abs(float(x) - float(y)) <= 1e-9 * max(1.0, abs(float(y)))
            else:
                ok = str(x) == y
            if not ok:
                return f"row {i} field {field}: served {x!r}, localize {y!r}"
    return None


def run_clients(url, count, frames, deadline):
    outs = [{"errors": [], "latencies": [], "answers": [], "busy": 0} for _ in range(count)]
    threads = [threading.Thread(target=stream, args=(url, frames, deadline, o)) for o in outs]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return outs


def percentile(values, p):
    values = sorted(values)
    return values[min(len(values) - 1, int(round(p / 100 * (len(values) - 1))))] * 1000


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--clients", type=int, default=4)
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--cli", default=str(REPO / "build" / "fmloc"))
    parser.add_argument("--deadline", type=float, default=240, help="seconds for the whole test")
    args = parser.parse_args()
    deadline = time.monotonic() + args.deadline
    clip = SHARED / "testdata" / "clip"
    with tempfile.TemporaryDirectory() as tmp:
        folder = pathlib.Path(tmp)
        (folder / "token").write_text(TOKEN + "\n")
        reference, _ = write_office(clip / "images", folder / "office")
        map_file = folder / "office.fmloc"
        subprocess.run([args.cli, "map", "build", "--model", clip / "tiny-a", "--sequence", reference, "--out",
                        map_file], check=True, capture_output=True)
        # The frame list: the test photos in a fixed cycle, as a poses.csv sequence for localize.
        photos = [p for p, *_ in QUERY_PHOTOS] + REFERENCE_PHOTOS
        queries = folder / "queries"
        queries.mkdir()
        rows, frames = ["image,tx,ty,tz,qx,qy,qz,qw"], []
        for i in range(args.frames):
            photo = photos[i % len(photos)]
            name = f"{i:04d}_{photo}"
            shutil.copyfile(clip / "images" / photo, queries / name)
            rows.append(f"{name},0,0,0,0,0,0,1")
            frames.append((name, (queries / name).read_bytes(), "image/png" if photo.endswith(".png") else "image/jpeg"))
        (queries / "poses.csv").write_text("\n".join(rows) + "\n")
        subprocess.run([args.cli, "localize", "--map", map_file, "--sequence", queries, "--out", folder / "online.csv",
                        "--filter", "hmm", "--online"], check=True, capture_output=True)
        with open(folder / "online.csv", newline="") as f:
            expected = list(csv.reader(f))[1:]

        def check(outs, label):
            failures = 0
            for c, out in enumerate(outs):
                problems = list(out["errors"])
                served = [row for (name, _, _), a in zip(frames, out["answers"]) for row in result_rows(name, a)]
                if not problems and (why := same_rows(served, expected)):
                    problems.append("answers differ from localize --filter hmm --online: " + why)
                stored = out.get("stored")
                if not problems and (stored is None or [a["seq"] for a in stored] != list(range(len(frames)))):
                    problems.append("the trajectory does not hold every frame once, in order")
                for p in problems:
                    print(f"{label} client {c}: {p}")
                failures += bool(problems)
            return failures

        failures = 0
        server = Server(args.cli, folder, map_file)
        try:
            one = run_clients(server.url, 1, frames, deadline)
            many = run_clients(server.url, args.clients, frames, deadline)
            resident = server.resident_mb()
        finally:
            server.stop()
        failures += check(one, "1 client") + check(many, f"{args.clients} clients")
        lat1 = one[0]["latencies"]
        latn = [s for o in many for s in o["latencies"]]
        cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name")),
                   "unknown CPU")
        print(f"CPU: {cpu}, {os.cpu_count()} cores")
        if lat1 and latn:
            print(f"1 client:  {len(lat1)} frames, p50 {percentile(lat1, 50):.1f} ms, p99 {percentile(lat1, 99):.1f} ms")
            print(f"{args.clients} clients: {len(latn)} frames, p50 {percentile(latn, 50):.1f} ms, "
                  f"p99 {percentile(latn, 99):.1f} ms, errors {sum(len(o['errors']) for o in many)}")
        weights_mb = (clip / "tiny-a" / "model.safetensors").stat().st_size / 2**20
        map_mb = map_file.stat().st_size / 2**20
        bound = weights_mb + map_mb + 100
        print(f"resident memory after the load: {resident:.1f} MB (bound: weights {weights_mb:.1f} + map "
              f"{map_mb:.1f} + 100 = {bound:.1f} MB)")
        failures += resident > bound

        full = Server(args.cli, folder, map_file, "--workers", "2", "--queue", "0", "--max-subscribers", "0")
        try:
            crowd = run_clients(full.url, 2 * args.clients, frames[:max(10, args.frames // 4)], deadline)
        finally:
            full.stop()
        expected = [r for r in expected if int(r[0][:4]) < max(10, args.frames // 4)]
        frames = frames[:max(10, args.frames // 4)]
        failures += check(crowd, "overfull")
        busy = sum(o["busy"] for o in crowd)
        print(f"overfull (2 workers, no queue, {2 * args.clients} clients): {busy} answers 503, every frame once")
        failures += busy == 0
    print("serve load test:", "FAILED" if failures else "passed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
