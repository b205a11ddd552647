"""Hostile and non-physical URDF files get one clear UrdfError, fast and in bounded memory.

Each refused case is loaded twice, through :class:`nnac.Robot` and through ``nnac info``, and the
message must say what is wrong, not only fail. The cases that used to hang or eat memory (loops of
joints, a 1000-link chain) run in a child process with a timeout and a 2 GiB address-space limit, so
that a regression fails the test instead of the machine (pytest-timeout is not installed).
"""

from __future__ import annotations

import json
import os
import re
import resource
import subprocess
import sys
import textwrap
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from nnac import Robot, UrdfError
from nnac.app.cli import main
from nnac.exceptions import NnacWarning
from nnac.model.catalog import preset_names, resolve
from nnac.model.collection import example_robot_data_arms, random_arms
from nnac.model.meshes import resolve_mesh_uri, visual_meshes
from nnac.model.urdf import read_urdf
from nnac.model.urdf_checks import MAX_JOINTS, MAX_URDF_BYTES

LIMIT = '<limit lower="-3" upper="3" effort="10" velocity="5"/>'
MEMORY_LIMIT = 2 << 30  # [bytes] for the child processes


def inertial(mass="1", origin="", **moments) -> str:
    """An <inertial>; a moment given as None is left out."""
    values = {"ixx": "0.01", "iyy": "0.01", "izz": "0.01", "ixy": "0", "ixz": "0", "iyz": "0"}
    values.update(moments)
    attributes = " ".join(f'{k}="{v}"' for k, v in values.items() if v is not None)
    return f'<inertial>{origin}<mass value="{mass}"/><inertia {attributes}/></inertial>'


OK = inertial()


def link(name: str, body: str = OK) -> str:
    return f'<link name="{name}">{body}</link>'


def joint(name, parent, child, kind="revolute", axis="0 1 0", origin='xyz="0.3 0 0"', extra=""):
    axis_element = "" if axis is None else f'<axis xyz="{axis}"/>'
    limit = LIMIT if kind in ("revolute", "prismatic") else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f"<origin {origin}/>{axis_element}{limit}{extra}</joint>"
    )


def arm(b: str = OK, *, j2: str | None = None, extra: str = "") -> str:
    """base → a → b, two revolute joints about y (a planar arm in x-z): j1, then ``j2``."""
    j2 = joint("j2", "a", "b") if j2 is None else j2
    return link("base") + link("a") + link("b", b) + joint("j1", "base", "a") + j2 + extra


def document(body: str, prolog: str = "") -> str:
    return f'<?xml version="1.0"?>\n{prolog}<robot name="hostile">{body}</robot>\n'


@dataclass(frozen=True)
class Case:
    """A refused file: its text, the tool frame and axes to load it with, what the message says."""

    name: str
    text: str | bytes
    match: str  # a regular expression the one-line message must contain
    tool: str = "b"
    axes: str = "xz"
    size: int | None = None  # make the file sparse, this long [bytes]

    def write(self, folder: Path) -> Path:
        path = folder / f"{self.name}.urdf"
        path.write_bytes(self.text if isinstance(self.text, bytes) else self.text.encode())
        if self.size is not None:
            os.truncate(path, self.size)  # sparse: no disk used
        return path


def with_b(*args, **moments) -> str:
    """A file whose link b (the tool) has ``inertial(*args, **moments)``."""
    return document(arm(inertial(*args, **moments)))


def with_j2(kind="revolute", **attributes) -> str:
    """A file whose joint j2 (a → b) is ``joint("j2", "a", "b", kind, **attributes)``."""
    return document(arm(j2=joint("j2", "a", "b", kind, **attributes)))


def numbers(what: str, value: str, count: int = 1) -> str:
    """The message for an attribute that is not ``count`` finite numbers."""
    expected = "a finite number" if count == 1 else f"{count} finite numbers"
    return rf"{what} is {re.escape(repr(value))}, not {expected}"


MASSLESS = r"joint 'j2', the last movable joint before 'b', moves no mass"
NOT_PSD = r"link 'b' has an inertia tensor that is not positive semidefinite \(principal moments "
REVERSED = joint("j2", "a", "b").replace('lower="-3" upper="3"', 'lower="1" upper="-1"')
MIMIC = '<mimic joint="j1" multiplier="1"/>'
DTD = '<!DOCTYPE robot [<!ENTITY secret SYSTEM "file:///etc/passwd">]>\n'
DEEP = document(link("base", "<a>" * 5000 + "</a>" * 5000) + arm()[len(link("base")) :])
LOOSE = "".join(link(f"loose{k}") for k in range(MAX_JOINTS + 1))
NOT_UTF8 = b'<?xml version="1.0"?>\n<robot name="\xff\xfe">' + arm().encode() + b"</robot>"
NO_MASS = '<inertial><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>'
ZERO = {"ixx": "0", "iyy": "0", "izz": "0"}
TOOL = link("tool", "") + joint("tj", "b", "tool", "fixed")

CASES = [
    Case("mass-nan", with_b("nan"), numbers("link 'b' mass", "nan")),
    Case("mass-inf", with_b("inf"), numbers("link 'b' mass", "inf")),
    Case("mass-text", with_b("heavy"), numbers("link 'b' mass", "heavy")),
    Case("mass-negative", with_b("-1"), r"link 'b' has a negative mass -1 kg"),
    Case("mass-zero", with_b("0"), r"link 'b' has mass 0 but a non-zero inertia tensor"),
    Case("mass-missing", document(arm(NO_MASS)), r"link 'b' has an <inertial> without <mass> or"),
    Case("inertia-nan", with_b(ixx="nan"), numbers("link 'b' inertia ixx", "nan")),
    Case("inertia-missing-moment", with_b(izz=None), r"link 'b' inertia izz is missing"),
    Case("inertia-negative-moment", with_b(iyy="-0.01"), NOT_PSD + r"-0\.01, 0\.01, 0\.01 kg·m²\)"),
    Case("inertia-indefinite", with_b(ixy="0.02"), NOT_PSD + r"-0\.01, 0\.01, 0\.03 kg·m²\)"),
    Case("inertial-origin-inf", with_b(origin='<origin rpy="0 inf 0"/>'),
         numbers("link 'b' inertial origin rpy", "0 inf 0", 3)),
    Case("axis-zero", with_j2(axis="0 0 0"), r"joint 'j2' has a zero axis '0 0 0'"),
    Case("axis-tiny", with_j2(axis="0 1e-9 0"), r"joint 'j2' has a zero axis '0 1e-9 0'"),
    Case("axis-prismatic-zero", with_j2("prismatic", axis="0 0 0"), r"joint 'j2' has a zero axis"),
    Case("axis-nan", with_j2(axis="0 nan 1"), numbers("joint 'j2' axis", "0 nan 1", 3)),
    Case("axis-two-numbers", with_j2(axis="0 1"), numbers("joint 'j2' axis", "0 1", 3)),
    Case("origin-nan", with_j2(origin='xyz="0.3 nan 0"'),
         numbers("joint 'j2' origin xyz", "0.3 nan 0", 3)),
    Case("limits-reversed", document(arm(j2=REVERSED)),
         r"joint 'j2' has its lower limit 1 above its upper limit -1"),
    Case("mimic-on-chain", with_j2(extra=MIMIC),
         r"joint 'j2' on the chain to 'b' mimics joint 'j1': nnac does not model <mimic> joints"),
    Case("massless-last-link", document(arm("")), MASSLESS + r": link 'b' and the links beyond"),
    Case("massless-last-marker", with_b("0", **ZERO), MASSLESS),
    Case("massless-last-then-tool", document(arm("", extra=TOOL)),
         r"joint 'j2', the last movable joint before 'tool', moves no mass", tool="tool"),
    Case("doctype-entity", document(arm(), DTD), r"the file contains <!DOCTYPE: URDF needs no"),
    Case("deep-nesting", DEEP, r"the file nests elements more than 64 deep \(at <a>\)"),
    Case("too-many-links", document(arm() + LOOSE),
         rf"the file has {MAX_JOINTS + 4} <link> elements, more than the {MAX_JOINTS + 1} nnac"),
    Case("not-utf8", NOT_UTF8, r"cannot read the file as UTF-8 text: 'utf-8' codec can't decode"),
    Case("too-large", document(arm()), r"the URDF is 50\.0 MB, more than the 50 MB nnac reads",
         size=MAX_URDF_BYTES + 1),
]  # fmt: skip


@pytest.mark.parametrize("case", CASES, ids=lambda case: case.name)
def test_robot_refuses_with_a_message_that_names_the_fault(case, tmp_path):
    path = case.write(tmp_path)
    with pytest.raises(UrdfError, match=case.match) as info:
        Robot(path, tool_frame=case.tool, axes=case.axes)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and "\n" not in message


@pytest.mark.parametrize("case", CASES, ids=lambda case: case.name)
def test_cli_refuses_with_one_line(case, tmp_path, capfd):
    path = case.write(tmp_path)
    code = main(["info", str(path), "--tool", case.tool, "--axes", case.axes])
    err = capfd.readouterr().err  # capfd: a C++ parser's complaint on fd 2 would count too
    assert code != 0
    assert len(err.splitlines()) == 1, err
    assert re.search(case.match, err) and err.startswith(f"nnac: error: {path}: ")


# --- the cases that used to hang or grow without bound, each in a bounded child process --------

CHILD = textwrap.dedent(
    """
    import contextlib, io, json, sys, time
    from nnac import Robot, NnacError
    from nnac.app.cli import main
    path, tool, axes = sys.argv[1:4]
    start = time.process_time()  # CPU time: what the machine's load does not stretch
    try:
        Robot(path, tool_frame=tool, axes=axes)
        error = None
    except NnacError as caught:
        error = f"{type(caught).__name__}: {caught}"
    seconds = time.process_time() - start
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr):
        code = main(["info", path, "--tool", tool, "--axes", axes])
    result = {"error": error, "seconds": seconds, "code": code, "stderr": stderr.getvalue()}
    print(json.dumps(result))
    """
)


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def run_bounded(code: str, *args: str, timeout: float = 60.0) -> dict:
    """Run ``code`` in a child Python with a timeout [s] and 2 GiB of address space; its JSON."""
    try:
        done = subprocess.run(
            [sys.executable, "-c", code, *args],
            capture_output=True,
            text=True,
            timeout=timeout,
            preexec_fn=_limit_memory,
            env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])},
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"did not finish within {timeout} s (a loop that never ends?)")
    assert done.returncode == 0, f"the child failed (out of memory?): {done.stderr[-2000:]}"
    return json.loads(done.stdout.strip().splitlines()[-1])


def _long_chain(count: int) -> str:
    body = link("l0") + "".join(
        link(f"l{k + 1}") + joint(f"j{k + 1}", f"l{k}", f"l{k + 1}") for k in range(count)
    )
    return document(body)


def with_extra(extra: str) -> str:
    return document(arm(extra=extra))


CYCLE2 = link("x") + link("y") + joint("jx", "x", "y") + joint("jy", "y", "x")
CYCLE3 = "".join(link(n) for n in "xyzw") + "".join(
    joint(n, p, c)
    for n, p, c in (("jx", "z", "x"), ("jy", "x", "y"), ("jz", "y", "z"), ("jw", "z", "w"))
)
NO_ROOT = link("base") + link("a") + joint("j1", "base", "a") + joint("back", "a", "base")

RISKY = [
    Case("self-loop-detached", with_extra(link("c") + joint("jc", "c", "c")),
         r"joint 'jc' has link 'c' as both parent and child", tool="c", axes="x"),
    Case("self-loop-on-chain", with_extra(joint("jb", "b", "b")),
         r"joint 'jb' has link 'b' as both parent and child"),
    Case("two-cycle-as-tool", with_extra(CYCLE2), r"joints 'jx', 'jy' form a loop of links "
         r"\('x' → 'y' → 'x'\) that the root does not reach", tool="x", axes="x"),
    Case("three-cycle-with-a-tail", with_extra(CYCLE3),
         r"joints 'jy', 'jz', 'jx' form a loop of links \('x' → 'y' → 'z' → 'x'\)",
         tool="w", axes="x"),
    Case("no-root", document(NO_ROOT),
         r"joints 'j1', 'back' form a loop of links \('base' → 'a' → 'base'\)",
         tool="a", axes="x"),
    Case("chain-of-1000", _long_chain(1000),
         rf"the file has 1000 <joint> elements, more than the {MAX_JOINTS} nnac accepts",
         tool="l1000"),
]  # fmt: skip


@pytest.mark.parametrize("case", RISKY, ids=lambda case: case.name)
def test_loops_and_huge_chains_are_refused_fast_in_bounded_memory(case, tmp_path):
    path = case.write(tmp_path)
    result = run_bounded(CHILD, str(path), case.tool, case.axes)
    assert result["error"] is not None and re.search(case.match, result["error"]), result
    assert result["error"].startswith(f"UrdfError: {path}: ")
    # CPU seconds, ≤ 0.03 here (a loop that grew with the chain would take far more)
    assert result["seconds"] < 1.0, f"refused, but only after {result['seconds']:.2f} s of CPU"
    assert result["code"] != 0 and len(result["stderr"].splitlines()) == 1
    assert re.search(case.match, result["stderr"])


def test_a_description_built_by_hand_around_a_loop_cannot_hang_chain_to():
    code = textwrap.dedent(
        """
        import json
        from nnac.model.urdf import UrdfDescription, UrdfJoint
        joints = {n: UrdfJoint(n, "revolute", p, c, 1.0, -1.0, 1.0)
                  for n, p, c in (("jx", "x", "y"), ("jy", "y", "x"))}
        description = UrdfDescription(None, "r", "", "base", ("base", "x", "y"), joints)
        try:
            description.chain_to("x")
            print(json.dumps({"error": None}))
        except Exception as error:
            print(json.dumps({"error": f"{type(error).__name__}: {error}"}))
        """
    )
    assert run_bounded(code)["error"] == "UrdfError: no path from 'base' to 'x'"


# --- what must still load -----------------------------------------------------------------------

OFFSET = '<origin xyz="0.2 0 0"/>'  # off the axis of j2, or M(q) would be singular
FINGER = link("finger") + joint(
    "jf", "b", "finger", "prismatic", "0 0 1", extra='<mimic joint="j2"/>'
)
MARKER = link("tool", inertial("0", **ZERO)) + joint("tj", "b", "tool", "fixed")
NOISE = {**ZERO, "ixy": "2.4e-20", "iyz": "-1e-20"}
VALID = {  # name: (file, tool), each the pattern of a real arm
    "mimic-off-chain": (with_extra(FINGER), "b"),  # a gripper's finger: locked like any joint
    "massless-tool-marker": (with_extra(MARKER), "tool"),  # UR's tool0, panda_link8
    "point-mass": (with_b("0.5", OFFSET, **ZERO), "b"),  # talos' force sensor
    "thin-rod": (with_b("0.1", ixx="0", iyy="1e-4", izz="1e-4"), "b"),  # finger_edu
    "rounding-noise": (with_b("1.3", OFFSET, **NOISE), "b"),  # icub: ±1e-20 on zero moments
    "triangle-equality": (with_b(ixx="0.01", iyy="0.01", izz="0.02"), "b"),  # a flat disc
    "default-axis": (with_j2(axis=None), "b"),
}  # fmt: skip


@pytest.mark.parametrize("name", sorted(VALID))
def test_physical_edge_cases_of_real_files_still_load(name, tmp_path):
    text, tool = VALID[name]
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # not even a warning
        robot = Robot(path, tool_frame=tool, axes="xz")
    assert robot.n == 2
    assert np.all(np.isfinite(robot.forward_dynamics(np.full(2, 0.3), np.zeros(2), np.zeros(2))))


def test_a_file_without_any_mass_loads_as_a_kinematic_description(tmp_path):
    path = tmp_path / "arm.urdf"
    links = "".join(link(name, "") for name in ("base", "a", "b"))
    path.write_text(document(links + joint("j1", "base", "a") + joint("j2", "a", "b")))
    assert Robot(path, tool_frame="b", axes="xz").jacobian(np.zeros(2)).shape == (2, 2)


def test_a_non_unit_axis_is_normalised_by_pinocchio(tmp_path):
    unit, scaled = tmp_path / "unit.urdf", tmp_path / "scaled.urdf"
    unit.write_text(document(arm()))
    scaled.write_text(document(arm(j2=joint("j2", "a", "b", axis="0 3 0"))))
    q = np.array([0.4, -0.7])
    np.testing.assert_allclose(
        Robot(scaled, "b", "xz").jacobian(q), Robot(unit, "b", "xz").jacobian(q), atol=1e-12
    )


def test_a_broken_triangle_inequality_is_only_a_warning_naming_the_link(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text(document(arm(inertial("1", ixx="0.001", iyy="0.001", izz="0.01"))))
    with pytest.warns(NnacWarning, match=r"the inertia of link 'b' breaks the triangle inequality"):
        robot = Robot(path, tool_frame="b", axes="xz")
    assert robot.n == 2


ALLOWED_WARNINGS = {"allegro_index", "pr2_right_arm", "romeo_left_arm"}  # their files break it


def test_every_collection_catalog_and_random_arm_passes_the_checks_and_finds_its_meshes(tmp_path):
    entries = [(e.name, e.urdf, e.tool) for e in example_robot_data_arms()]
    entries += [(f"catalog {n}", resolve(n).urdf, resolve(n).tool_frame) for n in preset_names()]
    entries += [(e.name, e.urdf, e.tool) for e in random_arms(tmp_path, 20)]
    warned = set()
    for name, urdf, tool in entries:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            description = read_urdf(urdf)
            description.chain_to(tool)
        for files in visual_meshes(description).values():
            assert all(path.is_file() for path in files), name
        if any(issubclass(w.category, NnacWarning) for w in caught):
            warned.add(name)
    assert warned <= ALLOWED_WARNINGS


# --- mesh paths stay in their package or the URDF's folder --------------------------------------


@pytest.fixture
def package(tmp_path) -> Path:
    """tmp/my_pkg/{urdf/arm.urdf, meshes/a.stl}, and a secret beside the package."""
    root = tmp_path / "my_pkg"
    (root / "meshes").mkdir(parents=True)
    (root / "urdf" / "meshes").mkdir(parents=True)
    (root / "meshes" / "a.stl").write_text("solid a\nendsolid a\n")
    (root / "urdf" / "meshes" / "b.stl").write_text("solid b\nendsolid b\n")
    (tmp_path / "secret.stl").write_text("solid secret\nendsolid secret\n")
    return root


def _with_mesh(package: Path, uri: str) -> Path:
    visual = f'<visual><geometry><mesh filename="{uri}"/></geometry></visual>'
    path = package / "urdf" / "arm.urdf"
    path.write_text(document(link("base", visual) + arm()[len(link("base")) :]))
    return path


ESCAPES = [
    ("package://../../../../etc/passwd", r"names no package folder"),
    ("package:///etc/passwd", r"names no package folder"),
    ("package://my_pkg/../../../etc/passwd", r"points outside package 'my_pkg'"),
    ("package://my_pkg/../secret.stl", r"points outside package 'my_pkg'"),
    ("package://my_pkg//etc/passwd", r"points outside package 'my_pkg'"),
    ("../../secret.stl", r"points outside the URDF's folder"),
    ("meshes/../../../secret.stl", r"points outside the URDF's folder"),
    ("file:///etc/passwd", r"points outside the URDF's folder"),
    ("/etc/passwd", r"points outside the URDF's folder"),
]


@pytest.mark.parametrize(("uri", "match"), ESCAPES, ids=[uri for uri, _ in ESCAPES])
def test_mesh_uris_that_leave_their_folder_are_refused(package, uri, match):
    path = _with_mesh(package, uri)
    robot = Robot(path, tool_frame="b", axes="xz")  # meshes are read only when shown
    expected = rf"{re.escape(str(path))}: mesh {re.escape(repr(uri))} {match}"
    with pytest.raises(UrdfError, match=expected):
        robot.visual_meshes()
    with pytest.raises(UrdfError, match=expected):
        robot.visual_geometry()
    with pytest.raises(UrdfError, match=expected):
        resolve_mesh_uri(uri, path, (package.parent,))


def test_mesh_uris_inside_their_folder_still_resolve(package, tmp_path):
    urdf = _with_mesh(package, "meshes/b.stl")
    inside = {
        "package://my_pkg/meshes/a.stl": package / "meshes" / "a.stl",
        "package://my_pkg/meshes/../meshes/a.stl": package / "meshes" / ".." / "meshes" / "a.stl",
        "meshes/b.stl": package / "urdf" / "meshes" / "b.stl",
        "./meshes/../meshes/b.stl": package / "urdf" / "meshes" / ".." / "meshes" / "b.stl",
        f"file://{package}/urdf/meshes/b.stl": package / "urdf" / "meshes" / "b.stl",
    }
    for uri, expected in inside.items():
        assert resolve_mesh_uri(uri, urdf) == expected, uri
    # a ROS symlink install links each mesh to its source tree: still the package's mesh
    (package / "meshes" / "linked.stl").symlink_to(tmp_path / "secret.stl")
    assert resolve_mesh_uri("package://my_pkg/meshes/linked.stl", urdf).is_file()


def test_a_mesh_uri_must_name_a_mesh_file_and_no_system_folder(package):
    # /etc is an ancestor's "etc" folder only for the file system's root: not a package
    path = _with_mesh(package, "package://etc/passwd")
    with pytest.raises(UrdfError, match=r"mesh 'package://etc/passwd' is not a mesh file"):
        resolve_mesh_uri("package://etc/passwd", path)
    import tempfile

    shallow = Path(tempfile.mkdtemp(dir="/tmp")) / "arm.urdf"  # few ancestors: all of them listed
    with pytest.raises(UrdfError, match=r"mesh 'package://etc/hosts.stl' not found") as error:
        resolve_mesh_uri("package://etc/hosts.stl", shallow)
    assert "/tmp/etc/hosts.stl" in str(error.value)
    assert " /etc/hosts.stl" not in str(error.value)  # not even looked for there
    with pytest.raises(UrdfError, match=r"mesh 'meshes/b.txt' is not a mesh file \(nnac reads "):
        resolve_mesh_uri("meshes/b.txt", path)
