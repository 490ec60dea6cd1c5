"""Fuzzing the loader and the commands: broken missions give errors and documented exit codes."""

from __future__ import annotations

import json
import math
import os
import resource
import shutil
import subprocess
import sys

import pytest
from arborist.behaviours.params import Param
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_mission_support import ROOT, generic_registry

from arborist.mission import Issue, validate_mission

REGISTRY = generic_registry()
EXAMPLE = (ROOT / "missions/examples/sort_shaped.yaml").read_text(encoding="utf-8")
FALLBACK = (ROOT / "missions/examples/fallback.yaml").read_text(encoding="utf-8")
FUZZ = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def check(tmp_path, text: str) -> list[Issue]:
    path = tmp_path / "fuzz.yaml"
    path.write_text(text, encoding="utf-8")
    _, issues = validate_mission(path, REGISTRY)
    for issue in issues:
        assert issue.file and issue.line >= 1 and issue.column >= 1 and issue.message
    return issues


@FUZZ
@given(cut=st.integers(min_value=0, max_value=len(EXAMPLE)))
def test_truncated_missions_give_errors_only(tmp_path, cut):
    check(tmp_path, EXAMPLE[:cut])


@FUZZ
@given(text=st.text(alphabet=st.sampled_from(list("{}[]:,-#&*!|>'\"%@` \n\tab01.")), max_size=120))
def test_random_yaml_like_text_gives_errors_only(tmp_path, text):
    check(tmp_path, text)


@FUZZ
@given(data=st.data())
def test_mutated_missions_give_errors_only(tmp_path, data):
    lines = FALLBACK.splitlines()
    index = data.draw(st.integers(0, len(lines) - 1))
    replacement = data.draw(st.sampled_from(["", "  - wait", "tree: 3", "  x: [", "    - {}"]))
    lines[index] = replacement
    check(tmp_path, "\n".join(lines))


yaml_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-5, 5)
    | st.floats(allow_nan=True)
    | st.text(max_size=8)
    | st.sampled_from(["sequence", "wait", "for_each", "subtree", "children", "child", "seconds"]),
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.dictionaries(
            st.sampled_from(
                [
                    "sequence",
                    "selector",
                    "wait",
                    "seconds",
                    "children",
                    "child",
                    "name",
                    "key",
                    "retry",
                    "attempts",
                    "for_each",
                    "items",
                    "as",
                    "subtree",
                    "x",
                ]
            ),
            inner,
            max_size=3,
        )
    ),
    max_leaves=12,
)


@FUZZ
@given(tree=yaml_values, blackboard=st.dictionaries(st.text(max_size=4), yaml_values, max_size=2))
def test_random_trees_give_errors_only(tmp_path, tree, blackboard):
    import yaml

    text = yaml.safe_dump({"tree": tree, "blackboard": blackboard, "device": "mock"})
    check(tmp_path, text)


@given(
    value=st.floats(allow_nan=True, allow_infinity=True) | st.integers() | st.text(max_size=3),
    low=st.floats(-10, 0),
    high=st.floats(0, 10),
)
def test_param_check_accepts_exactly_finite_numbers_in_range(value, low, high):
    param = Param(float, minimum=low, maximum=high, name="p")
    coerced, problem = param.check(value)
    ok = (
        isinstance(value, int | float)
        and not isinstance(value, bool)
        and math.isfinite(value)
        and low <= value <= high
    )
    assert (problem is None) == ok
    if ok:
        assert isinstance(coerced, float) and coerced == value


@FUZZ
@given(blob=st.binary(max_size=200))
def test_random_bytes_give_errors_only(tmp_path, blob):
    path = tmp_path / "fuzz.yaml"
    path.write_bytes(blob)
    _, issues = validate_mission(path, REGISTRY)
    assert issues, "random bytes are never a valid mission"


# ---------------------------------------------------------------------------------------------
# The commands themselves on mutated missions: `validate` and `run --device mock` in
# subprocesses (a timeout and a memory limit each), from the shipped missions and the hostile
# classes of test_hostile_input. Seeded by hypothesis; derandomized under the CI profile.


#: every exit status the commands document (README, docs/mission-reference.md)
EXIT_CODES = {0, 1, 2, 3, 4, 129, 130, 143}
#: a command that takes longer than this hangs (s)
HANG_S = 30
#: the address space each command may use (bytes), and the resident peak allowed (KiB)
ADDRESS_SPACE_BYTES = 8 * 1024**3
PEAK_RSS_KIB = 1024 * 1024
SHIPPED = sorted(
    str(p.relative_to(ROOT / "missions"))
    for p in (ROOT / "missions").rglob("*.yaml")
    if "tree:" in p.read_text(encoding="utf-8")
)
HUGE = "9" * 400
HOSTILE_VALUES = [
    HUGE,
    f"-{HUGE}",
    "-1",
    "0",
    "1.0e+309",
    ".nan",
    '"~nosuchuser_arborist/x.yaml"',
    '"a\\0b"',
    '"' + "x" * 300 + '"',
    "/dev/zero",
    "*nowhere",
    '"\\x07"',
    "[" * 80 + "]" * 80,
    "{source: -1, calibration: cameras/sim_calibration.yaml}",
    "&a [*a]",
]
HOSTILE_BLOCKS = [
    "blackboard:\n  a: &a [x, x, x, x, x, x, x, x, x, x]\n"
    + "".join(
        f"  {chr(98 + i)}: &{chr(98 + i)} [" + ", ".join([f"*{chr(97 + i)}"] * 10) + "]\n"
        for i in range(8)
    ),
    "subtrees:\n"
    + "".join(
        f"  f{i}: {{sequence: [{{subtree: f{i + 1}}}, {{subtree: f{i + 1}}}]}}\n" for i in range(22)
    )
    + "  f22: succeed\n",
    "subtrees:\n"
    + "".join(f"  c{i}: {{subtree: c{i + 1}}}\n" for i in range(200))
    + "  c200: succeed\n",
    "rate_hz: 0.001\ntimeout_s: 1\n",
    "plugins: exiting\n",
    "include: /etc/passwd\n",
    "camera: {source: sim, calibration: /dev/zero}\n",
    "robot: /dev/zero\n",
]
EXITING_PLUGIN = "import sys\nsys.exit(7)\n"


@pytest.fixture(scope="module")
def mission_tree(tmp_path_factory):
    """A copy of missions/ (relative paths keep working), with a plugin that exits."""
    root = tmp_path_factory.mktemp("fuzz") / "missions"
    shutil.copytree(ROOT / "missions", root)
    for folder in [root, *[p for p in root.rglob("*") if p.is_dir()]]:
        (folder / "exiting").mkdir(exist_ok=True)
        (folder / "exiting" / "bye.py").write_text(EXITING_PLUGIN)
    return root


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE_BYTES, ADDRESS_SPACE_BYTES))


def command(*args: str, cwd) -> subprocess.CompletedProcess:
    # one BLAS thread: its per-thread buffers would count against the address-space limit
    env = {
        **os.environ,
        "ARBORIST_NO_VIEW": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
    }
    try:
        result = subprocess.run(
            [sys.executable, "-m", "arborist", *args],
            capture_output=True,
            text=True,
            errors="replace",
            timeout=HANG_S,
            cwd=cwd,
            env=env,
            preexec_fn=_limit_memory,
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"arborist {' '.join(args)} hung for more than {HANG_S} s")
    output = result.stdout + result.stderr
    assert "Traceback" not in output, output[-3000:]
    assert "MemoryError" not in output, output[-3000:]
    assert result.returncode in EXIT_CODES, (result.returncode, output[-3000:])
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    assert peak < PEAK_RSS_KIB, f"a command used {peak} KiB"
    return result


@st.composite
def mutated_missions(draw):
    """(shipped mission path, mutated text)."""
    name = draw(st.sampled_from(SHIPPED))
    lines = (ROOT / "missions" / name).read_text(encoding="utf-8").splitlines()
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["value", "delete", "duplicate", "block", "truncate"]))
        index = draw(st.integers(0, len(lines) - 1))
        line = lines[index]
        if op == "value" and ":" in line:
            key = line.split(":", 1)[0]
            lines[index] = f"{key}: {draw(st.sampled_from(HOSTILE_VALUES))}"
        elif op == "delete" and len(lines) > 1:
            del lines[index]
        elif op == "duplicate":
            lines.insert(index, line)
        elif op == "block":
            block = draw(st.sampled_from(HOSTILE_BLOCKS))
            lines = [*block.splitlines(), *lines]
        elif op == "truncate":
            lines = lines[: max(1, index)]
    return name, "\n".join(lines) + "\n"


@settings(max_examples=4, deadline=None, suppress_health_check=list(HealthCheck))
@given(case=mutated_missions())
def test_the_commands_end_cleanly_on_mutated_missions(mission_tree, case):
    name, text = case
    path = mission_tree / name
    path = path.with_name(f"fuzzed-{path.name}")
    path.write_text(text, encoding="utf-8")
    report = path.with_suffix(".report.json")
    report.unlink(missing_ok=True)
    checked = command("validate", str(path), cwd=mission_tree)
    ran = command("run", str(path), "--device", "mock", "--report", str(report), cwd=mission_tree)
    assert ran.returncode != 0 or checked.returncode == 0
    if checked.returncode == 2:
        assert ran.returncode == 2  # what validate refuses never runs
    if ran.returncode != 4:
        data = json.loads(report.read_text(encoding="utf-8"))
        assert data["outcome"] in ("success", "failure", "timeout", "error", "invalid")
