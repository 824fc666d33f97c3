# Type stubs of the fmloc package, for editors and type checkers. The docstrings are in the
# module itself (help(fmloc.Localizer)). The parameters between "# <options NAME>" and
# "# </options>" are the options tables' keywords, written by python/stubgen.py from the module
# (PYTHONPATH=build/python python3 python/stubgen.py python/fmloc/__init__.pyi); the rest is by hand.
import os
from typing import Callable, Dict, List, Literal, Optional, overload, Sequence as Seq, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
MODES: Tuple[str, ...]

PathLike = Union[str, os.PathLike]
# A path, the bytes of a JPEG or PNG file, or a uint8 array HxW, HxWx3 or HxWx4.
Image = Union[PathLike, bytes, bytearray, npt.NDArray[np.uint8]]
# A list of images, an NxHxWxC uint8 array, or a Sequence.
Images = Union[Seq[Image], npt.NDArray[np.uint8], "Sequence"]
Format = Literal["RGB", "BGR", "RGBA", "GRAY"]
Layout = Literal["auto", "hf", "open_clip"]
Precision = Literal["fp32", "bf16"]
Mode = Literal["semantic", "local", "joint", "clip-global", "netvlad", "patchnetvlad"]
ProgressArg = Union[None, bool, Callable[["Progress"], Optional[bool]]]
LandmarkRule = Literal["intersect", "restrict"]
LandmarkEmpty = Literal["fallback", "room", "unknown"]
LandmarkSearch = Literal["leave-one-out", "greedy"]
SequenceFilter = Literal["none", "hmm", "hmm-smooth"]

class Error(RuntimeError): ...
class Cancelled(Error): ...

class Progress:
    step: Literal["build", "describe", "local-features", "verify", "netvlad"]
    done: int
    total: int
    processed: int
    seconds: float

class ProgressBar:
    def __init__(self, stream: object = ..., interval: float = 0.1) -> None: ...
    def __call__(self, progress: Progress) -> None: ...

class Frames:
    names: List[str]
    images: List[str]
    poses: npt.NDArray[np.float64]  # [N, 7]: tx, ty, tz, qx, qy, qz, qw; NaN rows without a pose
    rooms: List[Optional[str]]
    times_ns: List[Optional[int]]
    def __len__(self) -> int: ...

class Clip:
    def __init__(self, model: str, threads: int = 0, *,
                 # <options Clip>
                 layout: Literal["auto", "hf", "open_clip"] = "auto", batch_size: int = 16,
                 max_image_pixels: int = 89478485, precision: Literal["fp32", "bf16"] = "fp32",
                 # </options>
                 ) -> None: ...
    def encode_images(self, images: Union[Image, Images], format: Format = "RGB",
                      normalize: bool = False) -> npt.NDArray[np.float32]: ...
    def encode_texts(self, texts: Union[str, Seq[str]], normalize: bool = False) -> npt.NDArray[np.float32]: ...
    def tokenize(self, texts: Union[str, Seq[str]]) -> List[List[int]]: ...
    def preprocess(self, image: Image, format: Format = "RGB") -> npt.NDArray[np.float32]: ...
    @property
    def logit_scale(self) -> float: ...
    @property
    def logit_scale_exp(self) -> float: ...
    @property
    def image_size(self) -> int: ...
    @property
    def embed_dim(self) -> int: ...
    @property
    def context_length(self) -> int: ...

class Sequence:
    @property
    def dir(self) -> str: ...
    @property
    def layout(self) -> Literal["poses.csv", "tum", "images", "vpr-datasets"]: ...
    @property
    def frames(self) -> Frames: ...
    def has_poses(self) -> bool: ...
    def has_rooms(self) -> bool: ...
    def __len__(self) -> int: ...

def read_sequence(dir: PathLike, *,
                  # <options read_sequence>
                  require_poses: bool = False, skip_unmatched_tum_frames: bool = False,
                  keep_unmatched_tum_frames: bool = False, require_image_files: bool = True,
                  # </options>
                  ) -> Sequence: ...
def read_queries(map: Union[Map, PathLike], dir: PathLike, *,
                 # <options read_queries>
                 require_poses: bool = False, skip_unmatched_tum_frames: bool = False,
                 keep_unmatched_tum_frames: bool = False,
                 # </options>
                 ) -> Sequence: ...
def default_object_labels() -> List[str]: ...
def default_room_labels() -> List[str]: ...
def read_label_file(file: PathLike) -> List[str]: ...

def build_map(sequence: PathLike, out: PathLike, *, model: str,
              # <options build_map>
              labels: List[str] = [], prompt: str = "a photo of a {}", top_k: int = 5,
              room_prompt: str = "I think I see a {l1}, {l2}, {l3}, {l4}, {l5} here. Therefore, this place is most probably a ",
              room_labels: List[str] = [], room_candidates: int = 5, theta: float = 0.75, llm_url: str = "",
              llm_model: str = "", llm_api: str = "completions", llm_samples: int = 5, llm_temperature: float = 0.7,
              embedding_url: str = "", embedding_model: str = "", server_deadline_s: float = 300.0,
              rebuild: bool = False, skip_unmatched_tum_frames: bool = False, local_features: bool = True,
              shard: str = "", netvlad: str = "", patchnetvlad_config: str = "speed",
              index_kind: Literal["auto", "exact", "ivf"] = "auto", index_exact_below: int = 50000,
              index_nprobe: int = 32, index_nlist: int = 0, layout: Literal["auto", "hf", "open_clip"] = "auto",
              threads: int = 0, batch_size: int = 16, max_image_pixels: int = 89478485,
              precision: Literal["fp32", "bf16"] = "fp32",
              # </options>
              progress: ProgressArg = None) -> Dict[str, object]: ...
def add_labels(map: PathLike, labels: List[str], *,
               # <options add_labels>
               model: Optional[PathLike] = None, allow_precision_mismatch: bool = False,
               labels_source: str = "the added labels", layout: Literal["auto", "hf", "open_clip"] = "auto",
               threads: int = 0, batch_size: int = 16, max_image_pixels: int = 89478485,
               precision: Literal["fp32", "bf16"] = "fp32",
               # </options>
               ) -> None: ...
def map_info(map: PathLike) -> Dict[str, object]: ...
def export_map(map: PathLike, out: PathLike) -> None: ...
def merge_maps(parts: List[PathLike], out: PathLike, *,
               # <options merge_maps>
               allow_missing: bool = False, index_kind: Literal["auto", "exact", "ivf"] = "auto",
               index_exact_below: int = 50000, index_nprobe: int = 32, index_nlist: int = 0,
               # </options>
               ) -> Dict[str, object]: ...
def index_map(map: PathLike, *,
              # <options index_map>
              nlist: int = 0,
              # </options>
              ) -> Dict[str, object]: ...

class _Search:
    """Map.search and Localizer.search (one text: one dict; a list: a list of dicts)."""
    @overload
    def search(self, texts: str, *, top: int = 5, by: Literal["frame", "room"] = "frame",
               prompt: Optional[str] = None, room_frames: int = 3,
               label_scores: Literal["cosine", "fused"] = "cosine") -> Dict[str, object]: ...
    @overload
    def search(self, texts: List[str], *, top: int = 5, by: Literal["frame", "room"] = "frame",
               prompt: Optional[str] = None, room_frames: int = 3,
               label_scores: Literal["cosine", "fused"] = "cosine") -> List[Dict[str, object]]: ...

class Map(_Search):
    def __init__(self, file: PathLike) -> None: ...
    def __len__(self) -> int: ...
    @property
    def file(self) -> str: ...
    @property
    def model(self) -> str: ...
    @property
    def labels(self) -> List[str]: ...
    @property
    def frames(self) -> Frames: ...
    def embeddings(self) -> npt.NDArray[np.float32]: ...
    def info(self) -> Dict[str, object]: ...

class Match:
    reference: str
    pose: Optional[npt.NDArray[np.float64]]  # [7]
    score: float
    s_obj: float
    s_room: float
    map: str

class Localization:
    room: str
    objects: List[Tuple[str, float]]
    landmarks_left_none: bool
    matches: List[Match]
    known: bool

class Localizer(_Search):
    def __init__(self, map: Union[Map, PathLike, List[Union[Map, PathLike]]], *,
                 # <options Localizer>
                 top_n: int = 5, min_score: Optional[float] = None, top_k: Optional[int] = None,
                 theta: Optional[float] = None, landmarks: List[str] = [],
                 landmark_rule: Literal["intersect", "restrict"] = "intersect",
                 landmark_empty: Literal["fallback", "room", "unknown"] = "fallback",
                 mode: Literal["semantic", "local", "joint", "clip-global", "netvlad", "patchnetvlad"] = "semantic",
                 patchnetvlad_candidates: Optional[int] = None, local_candidates: int = 20,
                 local_source: Optional[Literal["orb", "patchnetvlad", "file"]] = None,
                 local_scores_are_distances: bool = False, local_scores_order: Literal["higher", "lower"] = "higher",
                 local_scores_pairs: PathLike = "", model: Optional[PathLike] = None, netvlad: Optional[str] = None,
                 llm_url: Optional[str] = None, embedding_url: Optional[str] = None, server_deadline_s: float = 300.0,
                 answer_cache: PathLike = "", allow_precision_mismatch: bool = False, map_connections: PathLike = "",
                 index_kind: Literal["auto", "exact", "ivf"] = "auto", index_exact_below: int = 50000,
                 index_nprobe: int = 32, index_nlist: int = 0, layout: Literal["auto", "hf", "open_clip"] = "auto",
                 threads: int = 0, batch_size: int = 16, max_image_pixels: int = 89478485,
                 precision: Literal["fp32", "bf16"] = "fp32",
                 # </options>
                 local_scores: Union[None, PathLike, npt.NDArray[np.float32]] = None,
                 local_score_queries: Optional[List[str]] = None, progress: ProgressArg = None) -> None: ...
    def localize(self, frame: Image, format: Format = "RGB", name: Optional[str] = None) -> Localization: ...
    def localize_batch(self, frames: Images, format: Format = "RGB",
                       names: Optional[List[str]] = None) -> List[Localization]: ...
    def scores(self, frames: Union[Image, Images], format: Format = "RGB",
               names: Optional[List[str]] = None) -> npt.NDArray[np.float32]: ...
    @property
    def map(self) -> Map: ...
    @property
    def maps(self) -> List[Map]: ...

class Trajectory:
    def __init__(self, localizer: Localizer, *,
                 # <options Trajectory>
                 filter: Literal["none", "hmm", "hmm-smooth"] = "none",
                 filter_motion_m: Optional[Union[float, Literal["auto"]]] = 1.0,
                 filter_temperature: Optional[float] = None,
                 # </options>
                 ) -> None: ...
    @property
    def filter(self) -> SequenceFilter: ...
    @property
    def filter_motion(self) -> float: ...
    def localize(self, frame: Image, format: Format = "RGB", name: Optional[str] = None) -> Localization: ...
    def localize_batch(self, frames: Images, format: Format = "RGB",
                       names: Optional[List[str]] = None) -> List[Localization]: ...
    def whole(self) -> List[Localization]: ...
    def __len__(self) -> int: ...

Results = Union[PathLike, Dict[str, Localization], List[Localization]]
Evaluation = Dict[str, object]

ResultsFormat = Literal["auto", "fmloc", "csv", "patchnetvlad", "kapture-pairs", "hloc-pairs", "hloc-poses",
                        "vpr-preds"]
def evaluate(map: Union[Map, PathLike], results: Results, sequence: Union[Sequence, PathLike], *,
             recall_distance: Optional[float] = None, recall_ns: Optional[List[int]] = None,
             results_format: ResultsFormat = "auto") -> Evaluation: ...
def compare_modes(localizer: Localizer, sequence: Union[Sequence, PathLike], *,
                  # <options compare_modes>
                  online: bool = False, top_n: Optional[int] = None,
                  modes: List[Literal["semantic", "local", "joint", "clip-global", "netvlad", "patchnetvlad"]] = [],
                  filters: List[Literal["none", "hmm", "hmm-smooth"]] = [],
                  filter_motion_m: Optional[Union[float, Literal["auto"]]] = 1.0,
                  # </options>
                  recall_distance: Optional[float] = None,
                  recall_ns: Optional[List[int]] = None) -> Dict[str, Evaluation]: ...
def time_order(sequence: Union[Sequence, PathLike]) -> List[int]: ...
def align_trajectories(reference: Union[Sequence, PathLike], query: Union[Sequence, PathLike],
                       pairs: Union[PathLike, List[Union[Tuple[str, str], Tuple[str, str, npt.NDArray[np.float64]]]],
                                    None] = None, *,
                       # <options align_trajectories>
                       inlier_distance_m: float = 0.3, inlier_angle_deg: float = 5.0, similarity: bool = False,
                       min_inliers: int = 30, query_stride: int = 1,
                       # </options>
                       intrinsics: Optional[Tuple[float, float, float, float]] = None) -> Dict[str, object]: ...
class PatchNetVladExtractor:
    def __init__(self, checkpoint: PathLike, config: str, *,
                 # <options PatchNetVladExtractor>
                 threads: int = 0, max_image_pixels: int = 89478485,
                 # </options>
                 ) -> None: ...
    def extract(self, image: Image, format: Format = "RGB") -> Dict[str, object]: ...
    def write_features(self, images: Union[PathLike, List[PathLike]], out: PathLike, *,
                       progress: Union[Callable[[Progress], Optional[bool]], bool, None] = None) -> None: ...
def score_patchnetvlad_candidates(config: str, query: List[npt.NDArray[np.float32]],
                                  candidates: List[List[npt.NDArray[np.float32]]], *,
                                  threads: int = 0) -> Dict[str, object]: ...
def match_patchnetvlad(config: str, query_images: Union[PathLike, List[PathLike]],
                       index_images: Union[PathLike, List[PathLike]], query_features: PathLike,
                       index_features: PathLike, *,
                       # <options match_patchnetvlad>
                       threads: int = 0,
                       # </options>
                       out: Optional[PathLike] = None,
                       progress: Union[Callable[[Progress], Optional[bool]], bool, None] = None
                       ) -> List[Dict[str, object]]: ...
def to_markdown(result: Evaluation, title: str = "") -> str: ...
def comparison_markdown(methods: Dict[str, Evaluation]) -> str: ...
def recall_comparison_markdown(methods: Dict[str, Evaluation]) -> str: ...
def write_results_csv(file: PathLike, results: Dict[str, Localization]) -> None: ...
def learn_landmarks(localizer: Localizer, sequence: Union[Sequence, PathLike], *,
                    # <options learn_landmarks>
                    search: Literal["leave-one-out", "greedy"] = "leave-one-out", min_gain: float = 0.1,
                    holdout: float = 0.0,
                    # </options>
                    ) -> Dict[str, object]: ...
def learn_landmarks_from_map(localizer: Localizer, *,
                             # <options learn_landmarks_from_map>
                             search: Literal["leave-one-out", "greedy"] = "leave-one-out", min_gain: float = 0.1,
                             holdout: float = 0.0, exclude_radius: float = 2.0,
                             # </options>
                             ) -> Dict[str, object]: ...
def test_landmarks(localizer: Localizer, sequence: Union[Sequence, PathLike], landmarks: List[str]) -> Dict[str, object]: ...
def read_landmark_file(file: PathLike) -> Tuple[List[str], LandmarkRule]: ...
def suggest_labels(*, llm_url: str, llm_model: str,
                   # <options suggest_labels>
                   llm_api: str = "completions", llm_samples: int = 5, llm_temperature: float = 0.7,
                   rooms: List[str] = [], per_room: int = 10,
                   prompt: str = "List {n} static, distinctive objects that are typically found in a {room} and identify it: fixed furniture, appliances, fixtures and signs, not people and not small items that are carried around. Answer with the object names only, separated by commas.",
                   known_labels: List[str] = [], answer_cache: PathLike = "", server_deadline_s: float = 300.0,
                   # </options>
                   ) -> Dict[str, object]: ...

class RemoteTrajectory:
    id: str
    def localize(self, frame: Union[PathLike, bytes], seq: Optional[int] = None) -> Localization: ...
    def frames(self) -> List[Localization]: ...
    def close(self) -> None: ...
    def __enter__(self) -> "RemoteTrajectory": ...
    def __exit__(self, *exc: object) -> None: ...
class Client:
    def __init__(self, url: str, token: Optional[str] = None, timeout: float = 30.0, retries: int = 5) -> None: ...
    def localize(self, frame: Union[PathLike, bytes], **params: object) -> Localization: ...
    def trajectory(self, filter: Literal["none", "hmm", "hmm-smooth"] = "none", filter_motion_m: Optional[float] = 1.0,
                   filter_temperature: Optional[float] = None, mode: Optional[str] = None) -> RemoteTrajectory: ...
    def map(self) -> Dict[str, object]: ...
    def search(self, text: str, **params: object) -> Dict[str, object]: ...
