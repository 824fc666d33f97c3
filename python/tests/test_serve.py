"""fmloc.Client against `fmloc serve` on 127.0.0.1 (a free port): the same types and answers as
the local Localizer and Trajectory; the server is stopped with SIGTERM and must exit 0."""
import base64
import json
import os
import pathlib
import re
import socket
import struct
import subprocess
import sys
import threading
import time
import urllib.request

import pytest

import fmloc
from conftest import CLI, run_cli

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "bench"))
from serve_load import TOKEN, Server  # noqa: E402


def serving(folder, map_file):
    """fmloc serve of the map, stopped (SIGTERM, exit 0 checked) when the generator closes."""
    (folder / "token").write_text(TOKEN + "\n")
    server = Server(str(CLI), folder, map_file)
    try:
        yield server.url
    finally:
        server.stop()


@pytest.fixture(scope="module")
def server(tmp_path_factory, photo_map):
    yield from serving(tmp_path_factory.mktemp("serve"), photo_map)


def same(a, b):
    assert type(a) is type(b)
    assert a.room == b.room
    assert a.objects == pytest.approx(b.objects)
    assert [m.reference for m in a.matches] == [m.reference for m in b.matches]
    assert [m.score for m in a.matches] == pytest.approx([m.score for m in b.matches])
    assert [list(m.pose) for m in a.matches] == [list(m.pose) for m in b.matches]


def test_client_localizes_as_the_localizer(server, photo_map, photo_sequences):
    client = fmloc.Client(server, TOKEN)
    local = fmloc.Localizer(fmloc.Map(photo_map))
    images = fmloc.read_sequence(photo_sequences[1]).frames.images
    for image in images:
        same(client.localize(image), local.localize(image))
    assert len(client.localize(images[0], top_n=2).matches) == 2


def test_client_trajectory_is_the_online_filter(server, photo_map, photo_sequences):
    client = fmloc.Client(server, TOKEN)
    local = fmloc.Trajectory(fmloc.Localizer(fmloc.Map(photo_map)), filter="hmm")
    images = fmloc.read_sequence(photo_sequences[1]).frames.images
    with client.trajectory(filter="hmm") as path:
        answers = [path.localize(image, seq=i) for i, image in enumerate(images)]
        assert path.localize(images[0], seq=0).matches[0].reference == answers[0].matches[0].reference
        assert len(path.frames()) == len(images)
    for remote, image in zip(answers, images):
        same(remote, local.localize(image))


def test_client_searches_as_the_localizer(server, photo_map):
    client = fmloc.Client(server, TOKEN)
    local = fmloc.Localizer(fmloc.Map(photo_map))
    assert client.search("a coffee machine", by="room", top=2) == local.search("a coffee machine", by="room", top=2)
    assert client.search("pillow") == local.search("pillow")
    with pytest.raises(fmloc.Error, match="400: parameter q: empty"):
        client.search("  ")
    with pytest.raises(fmloc.Error, match="400: unknown parameter prompt"):
        client.search("sink", prompt="{}")


def test_client_errors_carry_the_servers_message(server):
    with pytest.raises(fmloc.Error, match="401: wrong token"):
        fmloc.Client(server, "not-the-token").map()
    with pytest.raises(fmloc.Error, match="400: parameter top_n"):
        fmloc.Client(server, TOKEN).localize(b"\xff\xd8\xff", top_n=0)
    with pytest.raises(fmloc.Error, match="422"):
        fmloc.Client(server, TOKEN).localize(b"\xff\xd8\xffnot a jpeg")


CHROMIUM = pathlib.Path("/usr/bin/chromium")
BROWSER_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--window-size=1100,620"]


class DevTools:
    """Headless Chromium on a page, read through its DevTools protocol (a WebSocket, spoken here
    with the standard library): the page's event stream never ends, so --dump-dom cannot wait for
    it; evaluate() reads the live DOM instead."""

    def __init__(self, url, profile):
        self.process = subprocess.Popen([str(CHROMIUM), *BROWSER_FLAGS, f"--user-data-dir={profile}",
                                         "--remote-debugging-port=0", url],
                                        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            port = None
            for line in self.process.stderr:
                found = re.search(r"DevTools listening on ws://127\.0\.0\.1:(\d+)/", line)
                if found:
                    port = int(found.group(1))
                    break
            assert port, "Chromium did not start its DevTools server"
            threading.Thread(target=self.process.stderr.read, daemon=True).start()  # keep its pipe drained
            targets = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10).read())
            page = next(t for t in targets if t["type"] == "page")
            path = page["webSocketDebuggerUrl"].split(str(port), 1)[1]
            self.socket = socket.create_connection(("127.0.0.1", port), timeout=20)
            key = base64.b64encode(os.urandom(16)).decode()
            self.socket.sendall((f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                                 f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                                 "Sec-WebSocket-Version: 13\r\n\r\n").encode())
            answer = b""
            while b"\r\n\r\n" not in answer:
                answer += self.socket.recv(4096)
            assert answer.startswith(b"HTTP/1.1 101"), answer
            self.buffer = answer.split(b"\r\n\r\n", 1)[1]
            self.next_id = 0
        except BaseException:
            self.close()
            raise

    def _send(self, text):
        data = text.encode()
        mask = os.urandom(4)
        header = bytes([0x81]) + (bytes([0x80 | len(data)]) if len(data) < 126 else
                                  bytes([0x80 | 126]) + struct.pack(">H", len(data)))
        self.socket.sendall(header + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))

    def _read(self, n):
        while len(self.buffer) < n:
            chunk = self.socket.recv(65536)
            assert chunk, "Chromium closed the DevTools connection"
            self.buffer += chunk
        data, self.buffer = self.buffer[:n], self.buffer[n:]
        return data

    def _receive(self):
        first, second = self._read(2)
        length = second & 0x7F
        if length == 126:
            length = struct.unpack(">H", self._read(2))[0]
        elif length == 127:
            length = struct.unpack(">Q", self._read(8))[0]
        return first & 0x0F, self._read(length)

    def call(self, method, **params):
        self.next_id += 1
        self._send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            opcode, payload = self._receive()
            if opcode == 1:
                message = json.loads(payload)
                if message.get("id") == self.next_id:
                    return message["result"]

    def evaluate(self, expression):
        return self.call("Runtime.evaluate", expression=expression, returnByValue=True)["result"].get("value")

    def close(self):
        if getattr(self, "socket", None):
            self.socket.close()
        self.process.terminate()
        try:
            self.process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()


def test_browser_page_draws_the_trajectory_and_the_room(server, photo_sequences, tmp_path):
    if not CHROMIUM.exists():
        pytest.skip("/usr/bin/chromium is missing (Debian's chromium; scripts/install-deps.sh installs it)")
    client = fmloc.Client(server, TOKEN)
    images = fmloc.read_sequence(photo_sequences[1]).frames.images
    references = len(client.map()["frames"])
    # The cookie comes from /?token=, which redirects to the page.
    browser = DevTools(f"{server}/?token={TOKEN}", tmp_path / "profile")
    try:
        state = """JSON.stringify({status: document.getElementById("status").textContent,
            refs: document.querySelectorAll("circle.ref").length, points: document.querySelectorAll("circle.point").length,
            paths: [...document.querySelectorAll("polyline.path")].map(p => p.dataset.trajectory),
            room: document.getElementById("room").textContent, trajectory: document.getElementById("trajectory").textContent,
            objects: document.querySelectorAll("#objects li").length, thumb: !document.getElementById("thumb").hidden})"""

        def wait_for(condition):
            seen = None
            for _ in range(200):
                seen = json.loads(browser.evaluate(state) or "{}")
                if seen and condition(seen):
                    return seen
                time.sleep(0.1)
            raise AssertionError(f"the page did not get there: {seen}")

        wait_for(lambda s: s["status"] == "live" and s["refs"] == references)
        # A scripted client streams the frames while the page watches.
        with client.trajectory(filter="hmm") as path:
            answers = [path.localize(image, seq=i) for i, image in enumerate(images)]
            seen = wait_for(lambda s: path.id in s["paths"] and s["trajectory"] == path.id
                            and s["points"] >= len(images))
            assert seen["room"] == answers[-1].room
            assert seen["objects"] == len(answers[-1].objects)
            assert seen["thumb"]
            # A question typed into the search box: the frames it finds are ringed on the plan.
            answer = client.search("a coffee machine", by="room")
            expected = [f["name"] for r in answer["rooms"] for f in r["frames"]]
            assert expected
            browser.evaluate('document.getElementById("q").focus()')
            browser.call("Input.insertText", text="a coffee machine")
            browser.evaluate('document.querySelector("#search button").click()')
            found = """JSON.stringify({rings: [...document.querySelectorAll("#found circle.hit")].map(c => c.dataset.frame),
                hits: document.querySelectorAll("#hits li").length, text: document.getElementById("searched").textContent})"""
            for _ in range(200):
                hits = json.loads(browser.evaluate(found))
                if hits["rings"]:
                    break
                time.sleep(0.1)
            assert hits["rings"] == expected
            assert hits["hits"] == len(answer["rooms"])
            assert "a coffee machine" in hits["text"]
            if os.environ.get("FMLOC_SERVE_SCREENSHOT"):  # docs/serve.png: FMLOC_SERVE_SCREENSHOT=docs/serve.png
                browser.call("Emulation.setDeviceMetricsOverride", width=1100, height=620, deviceScaleFactor=1,
                             mobile=False)
                time.sleep(0.5)
                shot = browser.call("Page.captureScreenshot", format="png")["data"]
                pathlib.Path(os.environ["FMLOC_SERVE_SCREENSHOT"]).write_bytes(base64.b64decode(shot))
    finally:
        browser.close()


def test_browser_page_escapes_text_of_the_map(tmp_path, clip_data):
    """A map whose room names are markup: the page shows them as text, and no element or script
    of theirs appears."""
    if not CHROMIUM.exists():
        pytest.skip("/usr/bin/chromium is missing")
    hostile = '<img src=x onerror="document.title=1">&amp;'
    reference = tmp_path / "reference"
    reference.mkdir()
    rows = ["image,tx,ty,tz,qx,qy,qz,qw,room"]
    for i, photo in enumerate(["pillow_flower.jpg", "pillow_hopper.jpg"]):
        (reference / photo).write_bytes((clip_data / "images" / photo).read_bytes())
        rows.append(f'{photo},{i},0,0,0,0,0,1,"{hostile.replace(chr(34), chr(34) * 2)}"')
    (reference / "poses.csv").write_text("\n".join(rows) + "\n")
    run_cli("map", "build", "--model", clip_data / "tiny-a", "--sequence", reference, "--out", tmp_path / "m.fmloc")
    for url in serving(tmp_path, tmp_path / "m.fmloc"):
        browser = DevTools(f"{url}/?token={TOKEN}", tmp_path / "profile")
        try:
            for _ in range(200):
                legend = browser.evaluate('document.getElementById("legend").textContent')
                if legend:
                    break
                time.sleep(0.1)
            assert legend == hostile
            # The text typed is shown as text too (the rooms found are those fmloc found in the
            # frames, not these names).
            browser.evaluate('document.getElementById("q").focus()')
            browser.call("Input.insertText", text=hostile)
            browser.evaluate('document.querySelector("#search button").click()')
            for _ in range(200):
                listed = browser.evaluate('document.getElementById("hits").textContent')
                if listed:
                    break
                time.sleep(0.1)
            assert hostile in browser.evaluate('document.getElementById("searched").textContent')
            assert browser.evaluate("document.querySelectorAll('#found circle.hit').length") == 2
            assert browser.evaluate("document.querySelectorAll('img').length") == 1  # the page's own
            assert browser.evaluate("document.title") == "fmloc serve"
        finally:
            browser.close()


def test_load_test_of_bench_passes():
    """bench/serve_load.py, small: 4 clients x 30 frames equal localize --filter hmm --online, and an
    overfull server answers 503 without losing a frame or feeding one twice."""
    done = subprocess.run([sys.executable, str(pathlib.Path(__file__).resolve().parents[2] / "bench" / "serve_load.py"),
                           "--cli", str(CLI), "--clients", "4", "--frames", "30", "--deadline", "120"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "serve load test: passed" in done.stdout
