"""The per-process cache of loaded arms: one load per distinct arm, and the load's warnings given
at every use, once per place under Python's default action, under the module that gave them."""

from __future__ import annotations

import warnings

import pytest

from nnac.exceptions import FrameNotFoundError
from nnac.model.robot_cache import CACHED_LOADS, cached_loads, load_robot

INERTIA = "breaks the triangle inequality"


def _load(urdf: str, tool: str = "tool"):
    return load_robot(urdf, tool, "xz", None, "none")


def _given(action: str, urdf: str, times: int = 2) -> list[list[str]]:
    """The inertia warnings each of ``times`` loads gives under the filter ``action``."""
    shown = []
    for _ in range(times):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter(action)
            _load(urdf)
        shown.append([str(w.message) for w in caught if INERTIA in str(w.message)])
    return shown


def test_an_arm_loads_once_and_its_warnings_come_at_every_use(odd_arm):
    before = cached_loads()
    first, second = _given("always", odd_arm)
    assert len(first) == 1 and second == first
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # one more kept, unless the suite's earlier tests have filled the cache already
        assert cached_loads() == min(before + 1, CACHED_LOADS)
        assert _load(odd_arm) is _load(odd_arm)


def test_under_the_default_action_each_warning_shows_once(odd_arm):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")  # (a change of filters starts Python's record afresh)
        for _ in range(3):
            _load(odd_arm)
    assert len([w for w in caught if INERTIA in str(w.message)]) == 1


def test_a_filter_on_the_warning_module_holds_for_every_use(odd_arm):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _load(odd_arm)
        module = _module_of(caught)
    for _ in range(2):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            warnings.filterwarnings("ignore", module=module.replace(".", r"\."))
            _load(odd_arm)
        assert not [w for w in caught if INERTIA in str(w.message)]


def _module_of(caught) -> str:
    """The dotted module the inertia warning names as its place (from its file)."""
    import sys

    (warning,) = [w for w in caught if INERTIA in str(w.message)]
    names = [
        name for name, m in sys.modules.items() if getattr(m, "__file__", None) == warning.filename
    ]
    assert names and names[0].startswith("nnac.")
    return names[0]


def test_a_load_that_fails_still_gives_its_warnings_and_is_not_kept(odd_arm):
    before = cached_loads()
    for _ in range(2):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with pytest.raises(FrameNotFoundError):
                _load(odd_arm, tool="no_such_frame")
        assert [w for w in caught if INERTIA in str(w.message)]
    assert cached_loads() == before


def test_a_warning_from_a_file_of_no_module_still_comes_at_every_use(monkeypatch, odd_arm):
    import nnac.model.robot_cache as cache

    monkeypatch.setattr(cache, "_modules_by_file", dict)  # no module owns the warning's file
    assert [len(shown) for shown in _given("always", odd_arm)] == [1, 1]
