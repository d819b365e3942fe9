"""Startup (issue 13): the `study` command imports the heavy libraries only when a command needs
them. Each check runs in a fresh interpreter and reads its sys.modules."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HEAVY = ("control", "matplotlib", "scipy.signal", "scipy.optimize", "pandas", "rerun")


def _loaded_after(code: str, modules: tuple[str, ...] = HEAVY) -> set[str]:
    """The ``modules`` in sys.modules after running ``code`` in a new interpreter (whose
    environment has no MUJOCO_GL)."""
    probe = f"import json, sys\n{code}\nprint(json.dumps([m for m in {list(modules)!r} if m in sys.modules]))"
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, env=env)
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def test_importing_the_cli_imports_no_heavy_library() -> None:
    assert _loaded_after("import study.cli") == set()


def test_what_starts_the_trial_pool_first_imports_none_of_the_run_libraries() -> None:
    """`study run --jobs N` starts its fork server before its own imports (study.cli
    `_start_trial_pool`): what that takes must not import them itself (`study.warmup` would)."""
    run = ("numpy", "numba", "mujoco", "pinocchio", "pandas")
    assert _loaded_after("import study.cli, study.pool, study.run_libraries", run) == set()
    assert {"numba", "mujoco"} <= _loaded_after("import study.warmup", run)  # the probe can see them


def test_the_probe_sees_a_heavy_import() -> None:
    """The check above can fail: a sub-command's module imported eagerly is seen."""
    assert "pandas" in _loaded_after("import study.cli\nimport study.identify_cli")


def test_a_trial_runs_without_python_control_scipy_signal_matplotlib_or_rerun() -> None:
    """What `study run` of one trial imports: pandas for results.csv, none of the others."""
    loaded = _loaded_after(
        "import study.cli, study.runner\nfrom study.control.safety import HighPass\nHighPass(2.0, 1e-3)\n"
        # every task module, as `study.stability.check.design_tasks` imports them
        "from study.tasks import registry\nregistry.all_kinds()\n"
    )
    assert loaded <= {"pandas"}


def test_the_cli_imports_mujoco_without_its_opengl_backend() -> None:
    """`study` sets MUJOCO_GL=disable (unless set): MuJoCo then skips glfw and its version probe."""
    assert _loaded_after("import study.cli, mujoco", ("glfw", "mujoco")) == {"mujoco"}


def test_mujoco_alone_imports_glfw() -> None:
    """The check above can fail: without MUJOCO_GL, importing MuJoCo imports glfw."""
    assert _loaded_after("import mujoco", ("glfw", "mujoco")) == {"glfw", "mujoco"}


PROTOCOLS = Path(__file__).resolve().parent.parent / "protocols"
TASK_MODULES = (
    "study.tasks.force_step", "study.tasks.writing", "study.tasks.guidance", "study.tasks.identification",
)  # fmt: skip


@pytest.mark.parametrize(("protocol", "task"), [("force-step", "force_step"), ("writing-task", "writing")])
def test_the_design_check_of_a_run_imports_its_task_only(protocol: str, task: str) -> None:
    """`study.runner.design_guard` on a protocol outside the stability design imports the task
    module of the protocol, not every one (`study.stability.check.applies`)."""
    code = (
        "from study.protocols import load_protocol\nfrom study.runner import design_guard\n"
        f"design_guard(load_protocol({str(PROTOCOLS / protocol)!r} + '.toml'), None)\n"
    )
    assert _loaded_after(code, TASK_MODULES) == {f"study.tasks.{task}"}


def test_the_task_probe_sees_every_task_module() -> None:
    """The check above can fail: the message of a protocol outside the design imports them all."""
    code = (
        "from study.protocols import load_protocol\nfrom study.stability.check import check_applicable\n"
        f"try:\n    check_applicable(load_protocol({str(PROTOCOLS / 'force-step.toml')!r}))\n"
        "except ValueError:\n    pass\n"
    )
    assert _loaded_after(code, TASK_MODULES) == set(TASK_MODULES)


def test_help_lists_every_command_and_loads_each_on_use() -> None:
    from typer.testing import CliRunner

    from study.cli import app

    runner = CliRunner()
    shown = runner.invoke(app, ["--help"]).output
    commands = ["run", "demo", "plan", "schedule", "status", "report", "power", "replay", "bench",
                "identify", "check", "subjects", "protocols", "robot", "stability"]  # fmt: skip
    listed = [line.split()[0] for line in shown.split("Commands:")[1].splitlines() if line.strip()]
    assert set(commands) <= set(listed) and len(listed) == len(set(listed)), listed
    assert listed[: len(commands) - 6] == commands[:-6]  # the eager ones first, in their order
    for group, sub in [("subjects", "export-key"), ("subjects", "add"), ("stability", "region"),
                       ("stability", "robot")]:  # fmt: skip
        for _ in range(2):  # a second app() in the same process: each sub-command once
            text = runner.invoke(app, [group, "--help"]).output
            assert text.count(f"  {sub} ") == 1, text


@pytest.mark.parametrize("name", ["nosuch", "stabilty"])
def test_an_unknown_command_is_refused(name: str) -> None:
    from typer.testing import CliRunner

    from study.cli import app

    result = CliRunner().invoke(app, [name])
    assert result.exit_code == 2
    assert "No such command" in result.output


def test_study_run_freezes_the_heap_at_exit(tmp_path: Path) -> None:
    """`study run` spares the final garbage collections (`study.cli._load_run_libraries`): an atexit
    handler registered before the command runs after its own, and sees the objects frozen; its
    output is still printed in full (the error of a missing protocol file)."""
    probe = (
        "import atexit, gc, sys\n"
        "atexit.register(lambda: print('frozen', gc.get_freeze_count() > 0))\n"
        "from study.cli import app\n"
        "sys.argv[0] = 'study'\n"
        f"app(['run', {str(tmp_path / 'none.toml')!r}, '--out', {str(tmp_path / 'out')!r}])\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert out.returncode == 2, out.stderr
    assert "none.toml" in out.stderr
    assert out.stdout.strip().splitlines()[-1] == "frozen True"


def test_the_freeze_probe_sees_an_unfrozen_exit() -> None:
    """The check above can fail: a command that does not freeze leaves the count at 0."""
    probe = (
        "import atexit, gc\n"
        "atexit.register(lambda: print('frozen', gc.get_freeze_count() > 0))\n"
        "import study.cli\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "frozen False"


def _collections_while(code: str) -> dict[str, object]:
    """The garbage collections that ran during ``code`` (in a new interpreter that has imported
    study.cli), then whether the collector is on and how many objects are frozen."""
    probe = (
        "import gc, json, sys\n"
        "import study.cli\n"
        "seen = []\n"
        "gc.callbacks.append(lambda phase, info: phase == 'start' and seen.append(info['generation']))\n"
        f"{code}\n"
        "gc.callbacks.clear()\n"
        "print(json.dumps({'collections': len(seen), 'enabled': gc.isenabled(), "
        "'frozen': gc.get_freeze_count(), 'runner': 'study.runner' in sys.modules}))\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return dict(json.loads(out.stdout.strip().splitlines()[-1]))


def test_the_run_libraries_load_without_collections_and_stay_frozen() -> None:
    """numba's registries too (what the first kernel call would load: numba.np.arraymath)."""
    got = _collections_while("study.cli._load_run_libraries()\nassert 'numba.np.arraymath' in sys.modules")
    assert got["collections"] == 0 and got["enabled"] and got["runner"], got
    assert isinstance(got["frozen"], int) and got["frozen"] > 50_000, got


def test_the_collection_probe_sees_the_collections_of_a_plain_import() -> None:
    """The check above can fail: importing the runner with the collector on runs collections."""
    got = _collections_while("import study.runner")
    assert isinstance(got["collections"], int) and got["collections"] > 0 and got["frozen"] == 0, got


DESIGN_MACHINERY = (
    "study.stability.tables", "study.stability.circle", "study.stability.criterion",
    "study.stability.flexibility", "study.stability.loop", "study.stability.delay",
    "study.stability.checkpoint",
)  # fmt: skip
SUBJECT_MODEL = (
    "study.subjects.subject", "study.subjects.guidance", "study.subjects.path",
    "study.subjects.path_table", "study.subjects.trajectories", "study.subjects.spring_intent",
)  # fmt: skip


def _run_then_loaded(protocol: str, out: Path, modules: tuple[str, ...], *overrides: str) -> set[str]:
    """The ``modules`` loaded after `study run` of ``protocol`` with ``overrides`` (one process)."""
    args = ["run", str(PROTOCOLS / protocol), "--out", str(out)]
    for item in ("protocol.duration_s=0.3", "protocol.repetitions=1", *overrides):
        args += ["--set", item]
    code = (
        "from study.cli import app\nsys.argv[0] = 'study'\n"
        f"try:\n    app({args!r})\nexcept SystemExit as e:\n    assert e.code in (0, None), e.code\n"
    )
    return _loaded_after(code, modules)


def test_a_force_step_run_imports_no_design_machinery_and_no_subject_model(tmp_path: Path) -> None:
    """A force-step trial has no synthetic subject and no stability design: `study run` of it
    imports neither (issue 13: every module costs its compilation at each start)."""
    assert _run_then_loaded("force-step.toml", tmp_path / "out", DESIGN_MACHINERY + SUBJECT_MODEL) == set()
    assert (tmp_path / "out" / "results.csv").is_file()


def test_the_run_probe_sees_the_design_and_the_subjects_of_a_guidance_run(tmp_path: Path) -> None:
    """The check above can fail: a linear-guidance run (damping from the design, a synthetic
    subject) imports both."""
    loaded = _run_then_loaded(
        "linear-guidance.toml", tmp_path / "out", DESIGN_MACHINERY + SUBJECT_MODEL, "subjects.n=1"
    )
    assert {"study.stability.tables", "study.stability.circle", "study.subjects.subject"} <= loaded
