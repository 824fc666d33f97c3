#!/usr/bin/env python3
"""Writes train_kind.pth.tar: a checkpoint as Patch-NetVLAD's train.py saves it (torch.save, zip
format, pickle protocol 2), without torch or numpy. Stand-in classes carry the module and names the
real ones have, so pickle writes the same globals, persistent ids, REDUCEs and BUILDs:

  {'epoch': 3, 'state_dict': OrderedDict (with _metadata), 'recalls': {1: np.float64, 5: ...},
   'best_score': np.float64, 'not_improved': 2, 'optimizer': {'state': ..., 'param_groups': [...]},
   'parallel': False}

state_dict: 'encoder.0.weight' float32 [2, 3] = 0..5; 'encoder.0.bias' [3] a parameter
(_rebuild_parameter) = 10, 11, 12; 'pool.centroids' [3, 2] the transpose of encoder.0.weight (a view of
the same storage, strides (1, 3)); 'WPCA.0.bias' [2] = -1.5, 2.25 at offset 1 of a storage of 3. The
optimizer's momentum buffer is a LongStorage tensor (not state_dict: never read). Run from this folder.
"""
import collections
import io
import pickle
import struct
import sys
import types
import zipfile


def module(name):
    m = types.ModuleType(name)
    sys.modules[name] = m
    return m


torch, utils = module("torch"), module("torch._utils")
numpy, core, multiarray = module("numpy"), module("numpy.core"), module("numpy.core.multiarray")


def define(mod, name, obj):
    obj.__module__, obj.__qualname__ = mod.__name__, name
    setattr(mod, name, obj)
    return obj


for storage in ("FloatStorage", "LongStorage"):
    define(torch, storage, type(storage, (), {}))
rebuild_tensor = define(utils, "_rebuild_tensor_v2", lambda *a: None)
rebuild_parameter = define(utils, "_rebuild_parameter", lambda *a: None)
scalar = define(multiarray, "scalar", lambda *a: None)


class dtype:
    def __init__(self, name):
        self.name = name

    def __reduce__(self):
        return dtype, (self.name, False, True), (3, "<", None, None, None, -1, -1, 0)


define(numpy, "dtype", dtype)


class Storage:
    def __init__(self, key, kind, data):
        self.key, self.kind, self.data = key, kind, data


class Tensor:
    def __init__(self, storage, offset, size, stride, parameter=False):
        self.args = (storage, offset, size, stride, False, collections.OrderedDict())
        self.parameter = parameter

    def __reduce__(self):
        if self.parameter:
            return rebuild_parameter, (Tensor(*self.args[:4]), True, collections.OrderedDict())
        return rebuild_tensor, self.args


class Float64:
    def __init__(self, value):
        self.value = value

    def __reduce__(self):
        return scalar, (dtype("f8"), struct.pack("<d", self.value))


class Pickler(pickle.Pickler):
    def persistent_id(self, obj):
        if isinstance(obj, Storage):
            return ("storage", getattr(torch, obj.kind), obj.key, "cpu", len(obj.data) // 4 if obj.kind == "FloatStorage" else len(obj.data) // 8)
        return None


weight = Storage("0", "FloatStorage", struct.pack("<6f", 0, 1, 2, 3, 4, 5))
bias = Storage("1", "FloatStorage", struct.pack("<3f", 10, 11, 12))
wpca = Storage("2", "FloatStorage", struct.pack("<3f", 7, -1.5, 2.25))
momentum = Storage("3", "LongStorage", struct.pack("<2q", 1, 2))
state_dict = collections.OrderedDict([
    ("encoder.0.weight", Tensor(weight, 0, (2, 3), (3, 1))),
    ("encoder.0.bias", Tensor(bias, 0, (3,), (1,), parameter=True)),
    ("pool.centroids", Tensor(weight, 0, (3, 2), (1, 3))),
    ("WPCA.0.bias", Tensor(wpca, 1, (2,), (1,))),
])
state_dict._metadata = collections.OrderedDict([("", {"version": 1}), ("encoder", {"version": 1})])
checkpoint = {
    "epoch": 3,
    "state_dict": state_dict,
    "recalls": {1: Float64(0.5), 5: Float64(0.75)},
    "best_score": Float64(0.75),
    "not_improved": 2,
    "optimizer": {"state": {0: {"momentum_buffer": Tensor(momentum, 0, (2,), (1,))}},
                  "param_groups": [{"lr": 0.0001, "momentum": 0.9, "nesterov": False, "params": [0, 1]}]},
    "parallel": False,
}

buffer = io.BytesIO()
Pickler(buffer, protocol=2).dump(checkpoint)
with zipfile.ZipFile("train_kind.pth.tar", "w", zipfile.ZIP_STORED) as z:
    entries = [("data.pkl", buffer.getvalue())] + [("data/" + s.key, s.data) for s in (weight, bias, wpca, momentum)]
    for name, data in entries + [("version", b"3\n")]:
        z.writestr(zipfile.ZipInfo("train_kind.pth/" + name, date_time=(2024, 1, 1, 0, 0, 0)), data)
