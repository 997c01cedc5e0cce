"""Track: a frozen dataclass whose __init__ is written out (the generated one is ~2.5x slower).

The hand-written __init__ must behave exactly as the generated one would: every field by
position and by keyword, the default pointer, frozen instances, dataclasses.replace, equality
and repr; and subclasses (PropertyTrack) keep their generated __init__ with their own fields.
"""

from __future__ import annotations

import dataclasses
import inspect
import pickle

import numpy as np
import pytest

from animkit.anim.properties import PropertyTrack
from animkit.anim.track import Track

TIMES = np.array([0.0, 0.5, 1.0])
VALUES = np.arange(9.0).reshape(3, 3)


def test_init_takes_the_fields_in_order_with_the_default_pointer():
    names = [f.name for f in dataclasses.fields(Track)]
    assert list(inspect.signature(Track).parameters) == names
    by_position = Track(2, "translation", TIMES, VALUES, "LINEAR", "/animations/0/channels/1")
    by_keyword = Track(pointer="/animations/0/channels/1", interpolation="LINEAR", values=VALUES, times=TIMES,
                       path="translation", node=2)
    for track in (by_position, by_keyword):
        assert (track.node, track.path, track.interpolation, track.pointer) == (
            2, "translation", "LINEAR", "/animations/0/channels/1")
        assert track.times is TIMES and track.values is VALUES  # stored, not copied
        assert (track.start, track.end) == (0.0, 1.0)
    assert Track(0, "scale", TIMES, VALUES, "STEP").pointer == ""
    assert vars(by_position).keys() == set(names)  # nothing else stored
    with pytest.raises(TypeError):
        Track(0, "scale", TIMES, VALUES)  # interpolation has no default


def test_frozen_replace_pickle_equality_and_repr_as_a_dataclass():
    track = Track(1, "rotation", TIMES[:2], np.array([[0.0, 0, 0, 1], [0, 0, 1, 0]]), "LINEAR", "/p")
    with pytest.raises(dataclasses.FrozenInstanceError):
        track.node = 3
    moved = dataclasses.replace(track, node=4, interpolation="STEP")
    assert type(moved) is Track
    assert (moved.node, moved.interpolation, moved.pointer) == (4, "STEP", "/p")
    assert moved.times is track.times and track.node == 1
    back = pickle.loads(pickle.dumps(track))
    assert type(back) is Track and back.pointer == "/p" and np.array_equal(back.values, track.values)
    assert track == track and track != moved  # the generated __eq__ (field tuples; same arrays: same objects)
    assert repr(track).startswith("Track(node=1, path='rotation', times=array(")


def test_subclass_fields_and_init_unchanged():
    track = PropertyTrack(-1, "pointer", TIMES, VALUES[:, :1], "LINEAR", "/c", target="/materials/0/x",
                          kind="float", element=None)
    assert (track.node, track.path, track.pointer, track.target, track.kind, track.weight_nodes) == (
        -1, "pointer", "/c", "/materials/0/x", "float", ())
    assert dataclasses.replace(track, target="/y").target == "/y"
    with pytest.raises(dataclasses.FrozenInstanceError):
        track.target = "/z"
