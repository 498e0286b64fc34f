"""The ctypes mirrors and numpy dtypes against the Rust layouts (rust_layouts.json, written
from the Rust types by services/protocol/tests/python_layouts.rs), and the model table against
the Rust model registry the same file carries."""

import ctypes
import json
import pathlib

import numpy as np

from swarmlab import layout as L

RUST = json.loads((pathlib.Path(__file__).parent / "rust_layouts.json").read_text())


def test_every_message_has_the_rust_size_alignment_and_offsets():
    assert set(RUST["structs"]) == set(L.STRUCTS)
    for name, rust in RUST["structs"].items():
        cls = L.STRUCTS[name]
        assert ctypes.sizeof(cls) == rust["size"], name
        assert ctypes.alignment(cls) == rust["align"], name
        fields = {f: getattr(cls, f).offset for f, _ in cls._fields_}
        assert fields == rust["fields"], name
        assert cls.type_name() == f"swarmlab::{name}"


def test_the_numpy_views_have_the_same_layout():
    for dtype, name in [(L.FRAME_DTYPE, "RobotFrame"), (L.COMMAND_DTYPE, "RobotCommand"),
                        (L.STATE_DTYPE, "ControllerState")]:
        rust = RUST["structs"][name]
        assert dtype.itemsize == rust["size"]
        assert {f: dtype.fields[f][1] for f in dtype.names} == rust["fields"]


def test_the_protocol_version_is_the_worlds():
    assert L.PROTOCOL_VERSION == RUST["protocol"]


def test_the_model_table_is_the_rust_registry():
    rust = {wire: name for wire, name in RUST["models"]}
    assert len(rust) == len(RUST["models"]), "a wire byte twice in the Rust registry"
    missing = {w: n for w, n in rust.items() if L.MODELS.get(w) != n}
    extra = {w: n for w, n in L.MODELS.items() if w not in rust}
    assert not missing and not extra, (
        f"swarmlab.layout.MODELS differs from Model::ALL: add or fix {missing}, remove {extra}")


def test_a_view_reads_and_writes_the_memory_it_is_over():
    buf = (L.RobotCommand * 3)()
    arr = L.array_at(ctypes.addressof(buf), 3, L.COMMAND_DTYPE, True)
    arr["speed"] = [0.1, 0.2, 0.25]
    arr["state"]["queue"]["bits"][2] = 5
    assert [c.speed for c in buf] == [np.float32(x) for x in (0.1, 0.2, 0.25)]
    assert buf[2].state.queue.bits == 5
    ro = L.array_at(ctypes.addressof(buf), 3, L.COMMAND_DTYPE, False)
    assert not ro.flags.writeable
