"""The `study` command line."""

from __future__ import annotations

import atexit
import functools
import gc
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import typer

from study.cli_lazy import LazyCommand, LazyGroup

if TYPE_CHECKING:  # the heavy modules are imported by the commands that use them (issue 13)
    import pandas as pd

    from study.protocols.schema import Protocol
    from study.studies.catalog import Catalog
    from study.studies.latin import Balance

_SETTINGS: dict[str, Any] = {"rich_markup_mode": None, "add_completion": False}

# No command renders with MuJoCo's OpenGL: without an OpenGL backend, `import mujoco` skips glfw,
# whose import runs a second Python to read the GLFW library's version (~0.1 s of every command
# that simulates; issue 13). A MUJOCO_GL the user sets is kept.
os.environ.setdefault("MUJOCO_GL", "disable")


@functools.cache
def _subjects_app() -> typer.Typer:
    """`study subjects`: the sampling commands of study.subjects.cli and the study folder's
    participant commands defined here (registered once)."""
    from study.subjects.cli import app as subjects_app

    subjects_app.command("add")(subjects_add)
    subjects_app.command("export-key")(subjects_export_key)
    return subjects_app


@functools.cache
def _stability_app() -> typer.Typer:
    """`study stability` with its `robot` and `region` sub-commands."""
    from study.stability.cli import app as stability_app
    from study.stability.cli_region import app as stability_region_app
    from study.stability.cli_robot import app as stability_robot_app

    stability_app.add_typer(stability_robot_app)
    stability_app.add_typer(stability_region_app)
    return stability_app


def _identify() -> Any:
    from study.identify_cli import identify

    return identify


def _check() -> Any:
    from study.stability.cli_check import check

    return check


def _protocols_app() -> typer.Typer:
    from study.protocols_cli import app

    return app


def _robot_app() -> typer.Typer:
    from study.robots.cli import app

    return app


def _reproduce() -> Any:
    from study.reproduce.cli import reproduce_command

    return reproduce_command


class _Commands(LazyGroup):
    """The `study` group: the sub-commands below are imported only when they run."""

    settings = _SETTINGS
    lazy = {
        "identify": LazyCommand(_identify),
        "check": LazyCommand(_check),
        "subjects": LazyCommand(_subjects_app, "Synthetic subjects: sample and print cohorts."),
        "protocols": LazyCommand(_protocols_app, "The protocols: a list, or one in words."),
        "robot": LazyCommand(_robot_app, "Robot models: apparent inertia and other properties."),
        "stability": LazyCommand(_stability_app, "Stability design of seed 001: minimum admittance damping."),
        "reproduce": LazyCommand(_reproduce),
    }


app = typer.Typer(
    cls=_Commands,
    help="phri-study: run physical human-robot interaction studies in simulation.",
    no_args_is_help=True,
    **_SETTINGS,
)


def _load_run_libraries() -> None:
    """Import a run's libraries with the collector paused, the heap then frozen
    (`study.run_libraries`), and freeze the heap again at exit (issue 13: startup).

    0.6-0.9 s of a 1 s trial's `study run` went to the interpreter's final collections at exit,
    which walked the same ~200 000 objects of the imports. What the freeze at exit changes:
    objects in reference cycles are left to the operating system without their finalizers; the
    atexit handlers still run (this one first), the modules are cleared, stdout and stderr are
    flushed, and every file a command writes is closed before it returns (the runner writes each
    file whole and closes each trial's log itself). Idempotent.
    """
    from study.run_libraries import import_run_libraries

    atexit.unregister(gc.freeze)
    atexit.register(gc.freeze)
    import_run_libraries()


def _start_trial_pool(jobs: int) -> None:
    """With ``jobs`` > 1, start the trial pool's fork server before this process imports its own
    libraries and loads the protocol: it imports them and loads the cached kernels for its
    workers meanwhile, on the other core (`study.worker_preload`; issue 13: a study's start). A
    run found to have a single trial stops it (`_stop_trial_pool`); one that fails before its
    trials leaves it to exit with this process."""
    if jobs > 1:
        from study.pool import start_fork_server
        from study.run_libraries import TRIAL_POOL_PRELOAD

        start_fork_server(TRIAL_POOL_PRELOAD)


def _stop_trial_pool() -> None:
    """Stop the fork server `_start_trial_pool` started, if any (a run of one trial runs it here)."""
    from study.pool import stop_fork_server

    stop_fork_server()


def _fail(message: str, code: int = 2) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


@app.command()
def run(
    protocol: Annotated[Path, typer.Argument(help="Protocol file (TOML), e.g. protocols/force-step.toml")],
    out: Annotated[Path, typer.Option("--out", help="Output folder (must not hold results.csv)")] = Path(
        "logs/run"
    ),
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override a protocol field: KEY=VALUE (dotted key), repeatable"),
    ] = None,
    jobs: Annotated[int, typer.Option("--jobs", min=1, help="Parallel worker processes")] = 1,
    seed: Annotated[int | None, typer.Option("--seed", min=0, help="Override protocol.seed")] = None,
    cohort: Annotated[
        Path | None, typer.Option("--cohort", help="Cohort file (overrides subjects.cohort)")
    ] = None,
    rerun: Annotated[bool, typer.Option("--rerun", help="Also write a Rerun recording per trial")] = False,
    executor: Annotated[
        str, typer.Option("--executor", help="For a STUDY folder: local (process pool) or dask")
    ] = "local",
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="Dask scheduler address, e.g. tcp://host:8786")
    ] = None,
) -> None:
    """Run a protocol (subjects x conditions x repetitions), or the pending trials of a STUDY folder.

    Stop it with Ctrl-C or SIGTERM at any time: the running trials are abandoned cleanly (no
    partial file is left, a study's go back to pending), the workers stop, and a study resumes
    with `study run STUDY` (also after kill -9). A full disk stops it with one line (exit 2).
    """
    if protocol.is_dir():
        _load_run_libraries()
        _run_study(protocol, jobs, executor, scheduler)
        return
    _check_out_folder(out)  # the cheap refusals come before the fork server starts
    _start_trial_pool(jobs if protocol.is_file() else 1)
    _load_run_libraries()
    table = _run(protocol, out, list(set_ or []), jobs, seed, cohort, rerun)
    trials = f"{len(table)} trial{'' if len(table) == 1 else 's'}"
    typer.echo(f"wrote {out}/results.csv ({trials}) and {out}/trials/")
    _echo_summary(table)
    if (table["status"] == "failed").any():
        raise typer.Exit(1)


def _echo_summary(table: pd.DataFrame) -> None:
    """The per-status line of a finished run (e.g. "41 completed, 4 limit (joint 6)")."""
    from study.analysis.status import status_summary

    typer.echo(f"trials: {status_summary(table)}")


def _refuse_shadowed(proto: Protocol, overrides: list[str]) -> None:
    """Exit 2 on a ``--set`` of a base key that the protocol's conditions set themselves: it would
    be silently ignored (`study.protocols.shadowing`; `study check` refuses it the same way)."""
    from study.protocols.shadowing import shadow_message, shadowed

    if ignored := shadowed(proto, overrides):
        _fail(shadow_message(proto, ignored))


def _run(
    protocol: Path,
    out: Path,
    overrides: list[str],
    jobs: int,
    seed: int | None,
    cohort: Path | None,
    rerun: bool = False,
) -> pd.DataFrame:
    """Load, validate and run a protocol with a progress display; exit 2 on bad input or a full
    disk, 128 + the signal's number when stopped by SIGTERM or Ctrl-C."""
    from study.faults import RunInterrupted, stop_signals
    from study.protocols import ProtocolError, load_protocol
    from study.run_progress import RunProgress
    from study.runner import RunError, resolve_cohort, run_protocol, sample_subjects, trials
    from study.subjects.errors import SubjectError

    _check_out_folder(out)
    if seed is not None:
        overrides.append(f"protocol.seed={seed}")
    if cohort is not None:
        if not cohort.is_file():
            _fail(f"cohort file not found: {cohort} (--cohort)")
        overrides += ["subjects.source=cohort", f"subjects.cohort={cohort}"]
    try:
        proto = load_protocol(protocol, overrides)
        total = len(list(trials(proto, sample_subjects(proto, resolve_cohort(proto, cohort)))))
    except (ProtocolError, RunError, SubjectError) as exc:
        _fail(str(exc))
        raise  # unreachable: _fail exits
    if total < 2 and jobs > 1:  # run here, without the pool (study.runner.run_protocol)
        _stop_trial_pool()
    _refuse_shadowed(proto, overrides)
    shown = RunProgress(proto.meta.name, sys.stderr)
    with stop_signals():
        try:
            shown.start(total)
            return run_protocol(
                proto, out, overrides, jobs=jobs, progress=shown.advance, cohort=cohort, rerun=rerun
            )
        except (RunError, SubjectError) as exc:
            shown.close()
            _fail(str(exc))
            raise
        except RunInterrupted as exc:
            shown.close()
            typer.echo(
                f"stopped by {exc.signal_name}: {shown.finished} of {total} trials had finished and keep "
                f"their files in {out}/trials; the running ones were abandoned (no partial file left); "
                "results.csv is written by a complete run only: run again into a new --out folder, or "
                "plan a study (`study plan`), which resumes",
                err=True,
            )
            raise typer.Exit(exc.exit_code) from None
        finally:
            shown.close()


def _check_out_folder(out: Path) -> None:
    """Exit 2 before anything runs when --out cannot become a folder (it, or a parent, is a file)."""
    for folder in (out, *out.parents):
        if folder.exists():
            if not folder.is_dir():
                what = "is a file" if folder == out else f"lies under the file {folder}"
                _fail(f"--out {out} {what}: give a folder path (created if missing)")
            return


DEMO_OVERRIDES = ("subjects.n=3", "subjects.training_repetitions=0", "protocol.repetitions=1")


def _holds_a_demo(out: Path) -> bool:
    """``out`` holds the output of `demo` (writing-task.toml with `DEMO_OVERRIDES`, its manifest
    says), the one kind of run folder the demo may replace."""
    import json

    try:
        m = json.loads((out / "manifest.json").read_text())
    except (OSError, ValueError):
        return False
    return (
        isinstance(m, dict)
        and Path(str(m.get("protocol_file", ""))).name == "writing-task.toml"
        and m.get("overrides") == list(DEMO_OVERRIDES)
    )


@app.command()
def demo(
    out: Annotated[Path, typer.Option("--out", help="Output folder (replaced if it holds a demo)")] = Path(
        "logs/demo"
    ),
    jobs: Annotated[int, typer.Option("--jobs", min=1, help="Parallel worker processes")] = 2,
) -> None:
    """Main job on the defaults: a small writing study (3 subjects x var, hconst, lconst)."""
    _start_trial_pool(jobs)
    _load_run_libraries()
    import shutil

    import pandas as pd

    path = Path(__file__).resolve().parent.parent / "protocols" / "writing-task.toml"
    if not path.exists():
        _fail(f"{path} not found: run the demo from a checkout of phri-study")
    if (out / "results.csv").exists() and (out / "manifest.json").exists():
        if not _holds_a_demo(out):
            _fail(
                f"--out {out} holds a run that is not a demo's (its manifest.json names another "
                "protocol or other --set values); the demo replaces only its own output: give "
                "another --out folder"
            )
        shutil.rmtree(out)
    typer.echo(
        "demo study: the writing task of seed 000 Section VII-D, 3 synthetic subjects of "
        "subjects/default.toml, conditions var / hconst / lconst, DCI null-space task, LWR4 with "
        "its hardware effects"
    )
    table = _run(path, out, list(DEMO_OVERRIDES), jobs, None, None)
    cols = ["subject", "condition", "status", "time_s", "length_error_m", "mean_force_n", "work_j"]
    with pd.option_context("display.width", 120, "display.precision", 3):
        typer.echo(table[cols].to_string(index=False))
        done = table[table["status"] == "completed"]
        if not done.empty:
            means = done.groupby("condition", sort=False)[cols[3:]].mean()
            typer.echo("\nmeans over subjects (completed trials):")
            typer.echo(means.to_string())
    _echo_summary(table)
    typer.echo(
        "\nnote: 3 untrained subjects, one trial per condition: a demonstration of the pipeline, too "
        "small to test 000's findings (var faster than hconst needs practice: 000's subjects were "
        "trained, Section VII-D); `study run protocols/writing-task.toml` runs the protocol, "
        "`study reproduce 000` checks the seed's results item by item (docs/reproduction.md)"
    )
    typer.echo(f"\nwrote {out}/results.csv, {out}/trials/ and {out}/manifest.json")


def _run_study(folder: Path, jobs: int, executor: str, scheduler: str | None) -> None:
    """Run a study's pending trials; on SIGTERM / Ctrl-C stop cleanly and say how to resume."""
    from study.faults import RunInterrupted, stop_signals
    from study.run_progress import RunProgress
    from study.studies.executors import DaskExecutor, Executor, InlineExecutor, LocalExecutor
    from study.studies.folder import StudyError, run_study
    from study.studies.lock import StudyBusyError

    pool: Executor
    if executor == "dask":
        if not scheduler:
            _fail("--executor dask needs --scheduler ADDRESS (e.g. tcp://host:8786)")
        pool = DaskExecutor(scheduler)
    elif executor == "local":
        pool = LocalExecutor(jobs) if jobs > 1 else InlineExecutor()
    else:
        _fail(f"--executor {executor!r} is not one of: local, dask")
        return
    shown = RunProgress(str(folder), sys.stderr)
    with stop_signals():
        try:
            table = run_study(folder, progress=shown.advance, executor=pool, on_start=shown.start)
        except (StudyError, StudyBusyError) as exc:
            shown.close()
            _fail(str(exc))
            return
        except RunInterrupted as exc:
            shown.close()
            typer.echo(f"stopped by {exc.signal_name}: {_study_counts(folder)}", err=True)
            raise typer.Exit(exc.exit_code) from None
        finally:
            shown.close()
    typer.echo(f"{folder}: {len(table)} trials finished; results in {folder}/results.csv")
    _echo_summary(table)


def _study_counts(folder: Path) -> str:
    """``12 of 45 trials done and kept; ... resume with `study run STUDY```, after a stop."""
    from study.studies.catalog import FINISHED, Catalog

    cat = Catalog.open(folder / "catalog.sqlite")
    try:
        counts = cat.counts()
    finally:
        cat.close()
    done = sum(n for s, n in counts.items() if s in FINISHED)
    return (
        f"{done} of {sum(counts.values())} trials done and kept; the running ones were abandoned "
        f"(back to pending, partial logs removed); resume with `study run {folder}`"
    )


@app.command()
def plan(
    protocol: Annotated[Path, typer.Argument(help="Protocol file (TOML)")],
    out: Annotated[Path, typer.Option("--out", help="New study folder")],
    cohort: Annotated[
        Path | None, typer.Option("--cohort", help="Cohort file (default: the protocol's)")
    ] = None,
    seed: Annotated[
        int | None, typer.Option("--seed", min=0, help="Study seed (default: protocol.seed)")
    ] = None,
    analysis_plan: Annotated[
        Path | None, typer.Option("--plan", help="Analysis plan (default: analysis/<protocol>.toml)")
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="Override a protocol field: KEY=VALUE (dotted key), repeatable; frozen"),
    ] = None,
) -> None:
    """Plan a study: frozen protocol and cohort, subjects, counterbalanced blinded schedule, catalog."""
    from study.protocols import ProtocolError
    from study.runner import RunError
    from study.studies.folder import StudyError, plan_study
    from study.subjects.errors import SubjectError

    try:
        if set_:
            from study.protocols import load_protocol

            _refuse_shadowed(load_protocol(protocol, list(set_)), list(set_))
        folder = plan_study(protocol, out, cohort, seed, analysis_plan, list(set_ or []))
    except (StudyError, ProtocolError, RunError, SubjectError) as exc:
        _fail(str(exc))
        return
    typer.echo(f"planned {folder}: run it with `study run {folder}`")
    if not (folder / "analysis.toml").exists():
        typer.echo(
            f"note: no analysis plan was frozen with {folder} (none given with --plan, and no "
            "analysis/<protocol>.toml beside the protocol); `study report` will need --plan FILE",
            err=True,
        )


@app.command()
def schedule(
    study: Annotated[Path, typer.Argument(help="Study folder")],
    csv: Annotated[Path | None, typer.Option("--csv", help="Export the run sheet to this CSV")] = None,
    show_balance: Annotated[
        bool, typer.Option("--balance", help="How balanced the enrolled subjects' condition orders are")
    ] = False,
) -> None:
    """Print the run sheet per session (blinded condition codes), or its counterbalancing."""
    import pandas as pd

    from study.studies.enrolment import balance_of

    cat = _catalog(study)
    rows = pd.DataFrame([t.__dict__ for t in cat.trials()])
    balance = balance_of(cat)
    cat.close()
    if show_balance:
        typer.echo(_balance_text(balance))
        return
    planned = pd.read_csv(study / "schedule.csv", keep_default_na=False)
    flag = ["below_minimum"] if "below_minimum" in planned else []  # deliberately below the design
    rows = rows.merge(planned[["trial_id", "break_before_s", *flag]], on="trial_id", how="left")
    cols = ["session_id", "ordinal", "trial_id", "condition_code", "block", "repetition", "training"]
    sheet = rows[[*cols, "break_before_s", *flag, "status"]]
    if csv is not None:
        sheet.to_csv(csv, index=False)
        typer.echo(f"wrote {csv}")
        return
    for session, group in sheet.groupby("session_id", sort=False):
        typer.echo(f"session {session}")
        typer.echo(group.drop(columns="session_id").to_string(index=False))


def _balance_text(b: Balance) -> str:
    """The balance report: counts per position, carry-over counts, and the verdict."""
    import pandas as pd

    labels = sorted(b.positions, key=lambda c: (len(c), c))
    width = len(next(iter(b.positions.values()), []))
    positions = pd.DataFrame(
        [b.positions[c] for c in labels], index=labels, columns=[f"block {i + 1}" for i in range(width)]
    )
    after = pd.DataFrame(
        [[b.carryover.get((a, c), 0) if a != c else "-" for c in labels] for a in labels],
        index=[f"{a} then" for a in labels],
        columns=labels,
    )
    verdict = (
        f"{b.n_subjects} enrolled = {b.n_subjects // b.n_rows} full pass(es) of the {b.n_rows}-row square"
        if b.complete
        else f"{b.n_subjects} enrolled is not a multiple of the square's {b.n_rows} rows: "
        f"{b.missing} more enrolment(s) complete the next full pass"
    )
    return "\n".join(
        [
            f"enrolled subjects: {b.n_subjects}; balanced Latin square (Williams): {b.n_rows} rows",
            "",
            "subjects with each condition code in each block position:",
            positions.to_string(),
            "",
            "first-order carry-over (row: earlier block, column: the block right after it):",
            after.to_string(),
            "",
            f"positions balanced: {'yes' if b.positions_balanced else 'no'}; "
            f"carry-over balanced: {'yes' if b.carryover_balanced else 'no'}",
            verdict,
        ]
    )


@app.command()
def status(
    study: Annotated[Path, typer.Argument(help="Study folder")],
    as_json: Annotated[bool, typer.Option("--json", help="Machine-readable output")] = False,
) -> None:
    """Progress per session and condition code (integer trial counts) and the totals."""
    import json

    import pandas as pd

    from study.studies.catalog import STATUSES
    from study.studies.progress import progress

    cat = _catalog(study)
    summary = progress(cat.progress())
    cat.close()
    records = [c.__dict__ for c in summary.counts]
    if as_json:
        typer.echo(json.dumps({"progress": records, "totals": summary.totals()}))
        return
    frame = pd.DataFrame(records, columns=["session", "condition", "status", "trials"])
    table = frame.pivot(index=["session", "condition"], columns="status", values="trials")
    order = [s for s in STATUSES if s in table.columns]
    table = table[[*order, *sorted(set(table.columns) - set(order))]].fillna(0).astype(int)
    table.columns.name = None
    typer.echo(table.to_string(sparsify=False))
    typer.echo(summary.line())
    if summary.running:
        from study.studies.lock import lock_holder

        holder = lock_holder(study)
        if holder is None:
            typer.echo(
                f"no run holds {study} now: the {summary.running} trial(s) marked running were left by a "
                f"stopped run and go back to pending at the next `study run {study}`"
            )
        else:
            typer.echo(f"being run by pid {holder}")


def subjects_add(
    study: Annotated[Path, typer.Argument(help="Study folder")],
    name: Annotated[str, typer.Option("--name", help="Participant's name (kept only in the registry)")],
    age: Annotated[float, typer.Option("--age", help="Age [years]")],
    height_m: Annotated[float, typer.Option("--height-m", help="Height [m]")],
    handedness: Annotated[str, typer.Option("--handedness", help="right, left or ambidextrous")],
) -> None:
    """Register a real participant under a pseudonym (personal data only in participants.json) and
    schedule their session at the next row of the study's Latin square; prints the pseudonym."""
    from study.studies.enrolment import enrol_participant
    from study.studies.folder import StudyError
    from study.studies.lock import StudyBusyError

    if not (study / "catalog.sqlite").exists():
        _fail(f"{study} is not a study folder (no catalog.sqlite; create one with `study plan`)")
    try:
        enrolled = enrol_participant(study, name, age, height_m, handedness)
    except (ValueError, StudyError, StudyBusyError) as exc:
        _fail(str(exc))
        return
    typer.echo(enrolled.pseudonym)  # alone on stdout, for scripts
    e = enrolled
    typer.echo(
        f"{e.pseudonym}: session {e.session_id}, row {e.row} of the {e.n_rows}-row Latin square "
        f"(enrolled subject {e.subject_index + 1}), {e.n_trials} trials scheduled; "
        f"run them with `study run {study}`",
        err=True,
    )


def subjects_export_key(
    study: Annotated[Path, typer.Argument(help="Study folder")],
    csv: Annotated[Path | None, typer.Option("--csv", help="Write the key to this CSV")] = None,
) -> None:
    """The only way to link pseudonyms to participants: print (or export) the key."""
    import pandas as pd

    from study.studies.registry import export_key

    if not (study / "catalog.sqlite").exists():
        _fail(f"{study} is not a study folder (no catalog.sqlite; create one with `study plan`)")
    if not (study / "participants.json").exists():
        _fail(f"{study} has no participant registry (register one with `study subjects add`)")
    key = pd.DataFrame([p.__dict__ for p in export_key(study)])
    if csv is not None:
        key.to_csv(csv, index=False)
        typer.echo(f"wrote {csv}")
    else:
        typer.echo(key.to_string(index=False))


def _catalog(study: Path) -> Catalog:
    """The catalog of a study folder, its inputs checked; exit 2 with the reason otherwise."""
    from study.studies.folder import StudyError, open_study

    try:
        cat, _, _ = open_study(study)
    except StudyError as exc:
        _fail(str(exc))
        raise  # unreachable: _fail exits
    return cat


def _default_plan(folder: Path) -> Path:
    """analysis/<protocol name>.toml, else the task's default plan (`TaskKind.analysis_plan`),
    looked up in the working directory and the checkout."""
    import tomllib

    from study.tasks import registry

    proto = folder / "protocol.toml"
    meta = tomllib.loads(proto.read_text())["protocol"] if proto.exists() else {}
    names = [str(meta.get("name", ""))]
    if meta.get("task") in registry.kinds():
        names.append(registry.get(meta["task"]).analysis_plan or "")
    wanted = list(dict.fromkeys(n for n in names if n))
    for name in wanted:
        for root in (Path.cwd(), Path(__file__).resolve().parent.parent):
            candidate = root / "analysis" / f"{name}.toml"
            if candidate.exists():
                return candidate
    looked = " or ".join(f"analysis/{n}.toml" for n in wanted) or "analysis/<protocol>.toml"
    _fail(f"no analysis plan for {folder} (looked for {looked}); pass --plan FILE")
    raise AssertionError  # unreachable


@app.command()
def report(
    folder: Annotated[Path, typer.Argument(help="A study folder or a `study run` output folder")],
    plan: Annotated[
        Path | None, typer.Option("--plan", help="Analysis plan (default: the protocol's)")
    ] = None,
) -> None:
    """Statistics, tables, figures and report.md/.html of a finished run or study, in FOLDER/report/."""
    from study.analysis.plan import PlanError, load_plan
    from study.analysis.report import ReportError, write_report

    if not (folder / "results.csv").exists():
        _fail(f"{folder} has no results.csv (not a finished `study run` output or study folder)")
    frozen = folder / "analysis.toml"  # a study's plan, frozen when it was planned
    try:
        out = write_report(folder, load_plan(plan or (frozen if frozen.exists() else _default_plan(folder))))
    except (PlanError, ReportError, KeyError, ValueError) as exc:
        _fail(str(exc).strip("'\""))
        return
    grid = ", table_i.md" if (out / "table_i.md").exists() else ""
    typer.echo(f"wrote {out}/report.md, report.html, ttests.csv{grid} and figures")


@app.command()
def power(
    folder: Annotated[Path, typer.Argument(help="A pilot: study folder or `study run` output folder")],
    metric: Annotated[str, typer.Option("--metric", help="A results.csv column, e.g. time_s")],
    compare: Annotated[str, typer.Option("--compare", help="Two conditions, A,B")],
    target: Annotated[float, typer.Option("--power", help="Desired power")] = 0.8,
    alpha: Annotated[float, typer.Option("--alpha", help="Significance level")] = 0.05,
    design: Annotated[
        str,
        typer.Option(
            "--design",
            help="paired (within-subject: every subject runs both conditions) or independent; "
            "default: the test of the folder's analysis plan, else paired when the two conditions "
            "share their subjects",
        ),
    ] = "plan",
) -> None:
    """Effect size from a pilot and the number of subjects a study needs to detect it."""
    from study.analysis.power import pilot_comparison, required_n
    from study.analysis.report import ReportError, load_results

    names = [c.strip() for c in compare.split(",")]
    if len(names) != 2:
        _fail(f"--compare needs two conditions A,B, got {compare!r}")
    if design not in ("plan", "paired", "independent"):
        _fail(f"--design {design!r} is not one of: paired, independent")
    try:
        results, _, _ = load_results(folder)
        chosen, why = _power_design(folder, results, names, design)
        test: Literal["paired", "student"] = "paired" if chosen == "paired" else "student"
        run = pilot_comparison(results, metric, names[0], names[1], alpha, test)
        pilot = run.comparison
        est = required_n(pilot.effect, alpha, target, design="paired" if test == "paired" else "independent")
    except (ReportError, KeyError, ValueError) as exc:
        _fail(str(exc).strip("'\""))
        return
    left = ", ".join(f"{c} {run.n_left_out[c]} of {run.n_measured[c]}" for c in names)
    typer.echo(f"design: {chosen} ({why})")
    typer.echo(f"completed measured trials only; left out (not completed, no value or no pair): {left}")
    effect = "d_z" if test == "paired" else "Hedges' g"
    n_text = f"{pilot.n_a} pairs" if test == "paired" else f"{pilot.n_a} and {pilot.n_b} subjects"
    typer.echo(
        f"pilot: {names[0]} {pilot.mean_a:.4g} vs {names[1]} {pilot.mean_b:.4g} ({metric}, {n_text}), "
        f"{effect} = {pilot.effect:.3f} [{pilot.effect_low:.3f}, {pilot.effect_high:.3f}]"
    )
    needed = "subject pairs (each runs both conditions)" if test == "paired" else "subjects per condition"
    typer.echo(f"{needed} needed for power {target:g} at alpha {alpha:g}: {est.n_required} "
               f"({est.n_exact:.1f})")  # fmt: skip


def _power_design(folder: Path, results: pd.DataFrame, names: list[str], design: str) -> tuple[str, str]:
    """The design `power` computes for, and why: as asked, else the analysis plan's test (the
    folder's frozen analysis.toml, else analysis/<protocol>.toml), else paired when the two
    conditions were run by the same subjects."""
    import tomllib

    if design != "plan":
        return design, "--design"
    plan = folder / "analysis.toml"
    if not plan.exists():
        proto = folder / "protocol.toml"
        name = tomllib.loads(proto.read_text()).get("protocol", {}).get("name", "") if proto.exists() else ""
        roots = (Path.cwd(), Path(__file__).resolve().parent.parent)
        found = [r / "analysis" / f"{name}.toml" for r in roots]
        plan = next((p for p in found if name and p.exists()), plan)
    if plan.exists():
        test = str(tomllib.loads(plan.read_text()).get("analysis", {}).get("test", "student"))
        return ("paired" if test == "paired" else "independent"), f"the test of {plan}: {test}"
    subjects = [set(results.loc[results["condition"] == c, "subject"]) for c in names]
    if subjects[0] and subjects[0] == subjects[1]:
        return "paired", "no analysis plan; both conditions were run by the same subjects"
    return "independent", "no analysis plan; the conditions have different subjects"


@app.command()
def replay(
    log: Annotated[Path, typer.Argument(help="Trial log (.mcap) in the documented format")],
    save: Annotated[
        Path | None, typer.Option("--save", help="Write the recording to this .rrd instead of a viewer")
    ] = None,
) -> None:
    """Turn a trial log into a Rerun recording: the robot in 3-D, paths, forces, time series."""
    from study.logs import LogError
    from study.logs import replay as to_rerun

    if not log.exists():
        _fail(f"trial log not found: {log}")
    try:
        written = to_rerun(log, save=save)
    except LogError as exc:
        _fail(str(exc))
        return
    except RuntimeError as exc:  # no viewer can be spawned here
        _fail(f"cannot open a Rerun viewer ({exc}); use --save OUT.rrd")
        return
    typer.echo(f"wrote {written}" if written else "sent to the Rerun viewer")


@app.command()
def bench(
    steps: Annotated[int, typer.Option("--steps", min=100, help="Control steps per measurement")] = 5000,
    design: Annotated[
        bool, typer.Option("--design/--no-design", help="Also time the stability design (Figs. 5, 29)")
    ] = True,
    study: Annotated[
        bool,
        typer.Option("--study/--no-study", help="Also time the writing-task study at --jobs 2 (a minute)"),
    ] = False,
    cold_demo: Annotated[
        bool,
        typer.Option("--cold-demo", help="Also time the demo from a fresh copy, numba compiling anew"),
    ] = False,
) -> None:
    """Print the cost per 1 ms control step of the full loop beside the physics+dynamics floor."""
    from study.bench import run_bench

    rows = run_bench(steps)
    floor = {1: rows[0].us_per_step, 4: rows[1].us_per_step}
    typer.echo(f"{'what':<72} {'us/step':>9} {'x floor':>8} {'x real time':>12}")
    for i, r in enumerate(rows):
        ratio = ""
        rtf = ""
        if i in (2, 3):
            ratio = f"{r.us_per_step / floor[1 if i == 2 else 4]:.2f}"
            rtf = f"{1000.0 / r.us_per_step:.1f}"
        elif i < 2:
            rtf = f"{1000.0 / r.us_per_step:.1f}"
        typer.echo(f"{r.name:<72} {r.us_per_step:>9.1f} {ratio:>8} {rtf:>12} {r.note}")
    from study.bench import trial_bench

    typer.echo(f"\nwhole trials (issue 13)\n{'what':<96} {'figure':>8} {'floor':>8} {'target':>10}")
    for d in trial_bench(study_wall=study, cold_demo=cold_demo):
        typer.echo(f"{d.name:<96} {d.figure:>6.1f} {d.unit:<2} {d.floor:>6.1f} {d.unit:<2} {d.target:>10}")
    if not design:
        return
    from study.bench import design_bench

    typer.echo(f"\nstability design (issue 10)\n{'what':<84} {'figure':>8} {'floor':>8} {'target':>9}")
    for d in design_bench():
        typer.echo(f"{d.name:<84} {d.figure:>6.2f} {d.unit:<1} {d.floor:>6.2f} {d.unit:<1} {d.target:>9}")


def main() -> None:  # pragma: no cover
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(app())
