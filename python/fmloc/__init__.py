"""fmloc: vision-based robot localization with foundation models.

The C++ engine of fmloc (CLIP objects, a room from a language model, FM-Loc's semantic
similarity, local features and the paper's joint rule) with numpy arrays in and out::

    import fmloc
    fmloc.build_map("office/reference", "office.fmloc", model="clip-vit-base-patch32", progress=True)
    localizer = fmloc.Localizer(fmloc.Map("office.fmloc"))
    where = localizer.localize(frame_rgb)          # a path, JPEG/PNG bytes or an HxWx3 uint8 array
    print(where.room, where.matches[0].reference, where.matches[0].pose)

Errors are fmloc.Error (a RuntimeError) with the engine's one-line message. Every computation
releases the GIL, so Python threads localize in parallel.
"""

import ast
import functools
import inspect
import json
import os
import sys
import time
import urllib.error
import urllib.parse
import urllib.request

from . import _fmloc
from ._fmloc import (
    Cancelled,
    Clip,
    Error,
    Frames,
    Localization,
    Localizer,
    Map,
    Match,
    PatchNetVladExtractor,
    Progress,
    Sequence,
    Trajectory,
    __version__,
    add_labels,
    align_trajectories,
    build_map,
    compare_modes,
    comparison_markdown,
    default_object_labels,
    default_room_labels,
    evaluate,
    export_map,
    learn_landmarks,
    learn_landmarks_from_map,
    map_info,
    match_patchnetvlad,
    merge_maps,
    read_label_file,
    read_landmark_file,
    read_queries,
    read_sequence,
    recall_comparison_markdown,
    score_patchnetvlad_candidates,
    suggest_labels,
    test_landmarks,
    time_order,
    to_markdown,
    write_results_csv,
)

MODES = ("semantic", "local", "joint", "clip-global")
# The modes of a map built with netvlad=CHECKPOINT (its NetVLAD and patch descriptors).
NETVLAD_MODES = ("netvlad", "patchnetvlad")


class ProgressBar:
    """A progress= callable that draws one line on stderr, at most 10 times a second."""

    def __init__(self, stream=None, interval=0.1):
        self.stream = stream if stream is not None else sys.stderr
        self.interval = interval
        self._last = 0.0
        self._step = None

    def __call__(self, progress):
        now = time.monotonic()
        finished = progress.done == progress.total
        if progress.step == self._step and not finished and now - self._last < self.interval:
            return None
        self._step, self._last = progress.step, now
        rate = progress.processed / progress.seconds if progress.seconds > 0 else 0.0
        width = 24
        filled = width * progress.done // max(progress.total, 1)
        self.stream.write(f"\r{progress.step:<15} [{'#' * filled}{'-' * (width - filled)}] "
                          f"{progress.done}/{progress.total} frames, {rate:.1f}/s")
        if finished:
            self.stream.write("\n")
        self.stream.flush()
        return None


def _explicit_parameters(callable_):
    """The parameters pybind11 declares for a bound callable (the first line of its docstring,
    "name(a: T, *, b: T = 1, **kwargs) -> R"), without self and **kwargs."""
    line = (callable_.__doc__ or "").lstrip().splitlines()[0]
    header = line[line.index("("):].rsplit(" -> ", 1)[0]
    args = ast.parse(f"def f{header}: pass").body[0].args

    def parameter(arg, kind, default):
        value = inspect.Parameter.empty if default is None else ast.literal_eval(default)
        return inspect.Parameter(arg.arg, kind, default=value)

    positional = args.posonlyargs + args.args
    defaults = [None] * (len(positional) - len(args.defaults)) + list(args.defaults)
    out = [parameter(a, inspect.Parameter.POSITIONAL_OR_KEYWORD, d) for a, d in zip(positional, defaults)]
    out += [parameter(a, inspect.Parameter.KEYWORD_ONLY, d) for a, d in zip(args.kwonlyargs, args.kw_defaults)]
    return [p for p in out if p.name != "self"]


def _signature(name):
    """The inspect.Signature of a bound callable that takes an options table's keywords: its own
    parameters, then (keyword-only) the table's rows with their defaults, then its own keyword-only
    parameters with defaults (progress=)."""
    table, skipped = _fmloc._keywords[name]
    obj = getattr(_fmloc, name)
    explicit = _explicit_parameters(obj.__init__ if isinstance(obj, type) else obj)
    taken = {p.name for p in explicit} | set(skipped)
    options = [inspect.Parameter(row[0], inspect.Parameter.KEYWORD_ONLY, default=row[1])
               for row in _fmloc._options(table) if row[0] not in taken]
    keyword_only = inspect.Parameter.KEYWORD_ONLY
    first = [p for p in explicit if p.kind != keyword_only or p.default is inspect.Parameter.empty]
    last = [p for p in explicit if p.kind == keyword_only and p.default is not inspect.Parameter.empty]
    return inspect.Signature(first + options + last)


def _with_signature(name):
    """The bound callable `name` with its signature: a class gets __signature__ itself, a function
    a wrapper that has it (pybind11's functions take no attributes)."""
    obj = getattr(_fmloc, name)
    signature = _signature(name)
    if isinstance(obj, type):
        obj.__signature__ = signature
        return obj

    @functools.wraps(obj)
    def call(*args, **kwargs):
        return obj(*args, **kwargs)

    call.__signature__ = signature
    call.__module__ = __name__
    return call


for _name in _fmloc._keywords:
    globals()[_name] = _with_signature(_name)
del _name

class Client:
    """fmloc serve's client (docs/serve.md): frames go to the server, answers come back as the local
    Localizer's types. url: "http://127.0.0.1:8470"; token: the server's --token-file line.

        client = fmloc.Client("http://127.0.0.1:8470", token)
        where = client.localize("frame.jpg", top_n=3)      # fmloc.Localization
        kitchen = client.search("coffee machine", by="room")  # as Localizer.search
        with client.trajectory(filter="hmm") as path:
            where = path.localize(jpeg_bytes, seq=0)

    A frame is a path to a JPEG or PNG file or its bytes. A 503 (the server is full) is retried
    after its Retry-After, up to `retries` times; other errors raise fmloc.Error with the server's
    message.
    """

    def __init__(self, url, token=None, timeout=30.0, retries=5):
        self.url = url.rstrip("/")
        self.token = token
        self.timeout = timeout
        self.retries = retries

    def _request(self, method, path, body=None, content_type=None, params=None):
        target = self.url + path + ("?" + urllib.parse.urlencode(params) if params else "")
        headers = {"Content-Type": content_type} if content_type else {}
        if self.token:
            headers["Authorization"] = "Bearer " + self.token
        for attempt in range(self.retries + 1):
            request = urllib.request.Request(target, data=body, method=method, headers=headers)
            try:
                with urllib.request.urlopen(request, timeout=self.timeout) as answer:
                    data = answer.read()
                    return json.loads(data) if data else None, data
            except urllib.error.HTTPError as e:
                text = e.read()
                if e.code == 503 and attempt < self.retries:
                    time.sleep(float(e.headers.get("Retry-After", "1")))
                    continue
                try:
                    message = json.loads(text)["error"]
                except (ValueError, KeyError, TypeError):
                    message = text.decode("utf-8", "replace")
                raise Error(f"{method} {path}: {e.code}: {message}") from None
            except urllib.error.URLError as e:
                raise Error(f"{method} {path}: cannot reach {self.url}: {e.reason}") from None

    @staticmethod
    def _frame(frame):
        data = frame if isinstance(frame, (bytes, bytearray)) else open(os.fspath(frame), "rb").read()
        kind = "image/png" if bytes(data[:8]) == b"\x89PNG\r\n\x1a\n" else "image/jpeg"
        return bytes(data), kind

    def localize(self, frame, **params):
        """One frame on its own -> Localization. params: mode, top_n, min_score, top_k, theta,
        landmark_rule, landmark_empty."""
        body, kind = self._frame(frame)
        _, raw = self._request("POST", "/v1/localize", body, kind, params)
        return Localization._from_server(raw.decode())

    def trajectory(self, filter="none", filter_motion_m=1.0, filter_temperature=None, mode=None):
        """A trajectory on the server (TrajectoryOptions, mode) -> RemoteTrajectory."""
        motion = None if filter_motion_m == "auto" else filter_motion_m  # as fmloc.Trajectory: the map's step
        options = {"filter": filter, "filter_motion_m": motion, "filter_temperature": filter_temperature}
        if mode is not None:
            options["mode"] = mode
        answer, _ = self._request("POST", "/v1/trajectories", json.dumps(options).encode(), "application/json")
        return RemoteTrajectory(self, answer["id"])

    def map(self):
        """The map's frames, rooms and extent (GET /v1/map)."""
        return self._request("GET", "/v1/map")[0]

    def search(self, text, **params):
        """One text's ranking of the map's frames or rooms (GET /v1/search): the dict
        Localizer.search(text) returns. params: by, top, room_frames, label_scores."""
        return self._request("GET", "/v1/search", params={"q": text, **params})[0]


class RemoteTrajectory:
    """A trajectory on an fmloc serve: localize(frame, seq) feeds the next frame (a repeated seq
    returns the stored answer and does not feed the frame twice); close() ends it."""

    def __init__(self, client, id):
        self.client = client
        self.id = id

    def localize(self, frame, seq=None):
        body, kind = self.client._frame(frame)
        params = {"seq": seq} if seq is not None else None
        _, raw = self.client._request("POST", f"/v1/trajectories/{self.id}/frames", body, kind, params)
        return Localization._from_server(raw.decode())

    def frames(self):
        """Every answer so far, as Localizations."""
        answer, _ = self.client._request("GET", f"/v1/trajectories/{self.id}")
        return [Localization._from_server(json.dumps(f)) for f in answer["frames"]]

    def close(self):
        self.client._request("DELETE", f"/v1/trajectories/{self.id}")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


__all__ = [name for name in dir()
           if not name.startswith("_") and name not in ("ast", "functools", "inspect", "json", "os", "sys", "time", "urllib")]
