"""Running a campaign: chunks of runs on local threads or on a Dask cluster, streamed to Parquet.

A chunk is a range of run indices (about a second of work). Local threads run chunks in
parallel because the compiled core releases the GIL; a Dask client (LocalCluster or a remote
scheduler) runs them on its workers, which must have been built from the same C (the code hash).
Finished chunks are written as they arrive, so an interrupted campaign keeps them and --resume
runs only the rest; the table depends on run indices only, never on how the work was split.
"""

import itertools
import math
import os
import sys
import time
import tomllib
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

if TYPE_CHECKING:
    import distributed

from aerialmanip_cg import _core, pairs
from aerialmanip_cg.campaign import storage
from aerialmanip_cg.campaign.analysis import summarize
from aerialmanip_cg.campaign.design import unit_design, values_of
from aerialmanip_cg.campaign.figures import FIGURE_NAMES, campaign_figures, write_campaign_figures
from aerialmanip_cg.campaign.spec import MAX_RUNS, Campaign, CampaignError, parse_campaign
from aerialmanip_cg.core import LAYOUTS
from aerialmanip_cg.runs import LANE_BATCH, Interrupted, Stop, lane_cores, lane_eligible, run_states
from aerialmanip_cg.scenario import InitialState, Scenario
from aerialmanip_cg.simulation import METRICS, ROW_BYTES, STATUS_NAMES, Result, metrics, plan, simulate
from aerialmanip_cg.uncertainty import margin_of, seeded

# Target wall time of one chunk, and the bounds of its size in runs.
CHUNK_SECONDS = 1.0
MAX_CHUNK = 5000


def lane_plan(campaign: Campaign, lanes: int | None) -> tuple[int, str]:
    """(lanes, instruction set) a campaign runs with: lanes=None takes the widest core there is,
    1 the scalar core. Runs on the truth plant or with bs23 have no lane form: the scalar core."""
    if lanes is not None and (isinstance(lanes, bool) or not isinstance(lanes, int) or lanes < 1):
        raise CampaignError(f"lanes must be a positive integer or None, got {lanes!r}")
    eligible = lane_eligible(campaign.scenario)
    cores = lane_cores()
    if lanes is None:
        lanes = next(iter(cores), 1) if eligible else 1
    if lanes == 1:
        return 1, "scalar"
    if not eligible:
        raise CampaignError(f"{campaign.path}: the lane core runs the paper's model with rk4 only: use --lanes 1")
    if lanes not in cores:
        have = ", ".join(f"{n} ({isa})" for n, isa in cores.items()) or "none"
        raise CampaignError(f"no {lanes}-lane core on this machine (it has: {have}; 1 is the scalar core)")
    return lanes, cores[lanes]


@dataclass(frozen=True)
class Chunk:
    index: int
    start: int
    stop: int
    unit: np.ndarray  # the runs' points of the unit cube (design.unit_design)


@dataclass(frozen=True)
class CampaignResult:
    runs: pd.DataFrame  # one row per run, sorted by run
    summary: dict
    out: Path | None = None
    lanes: int = 1  # runs per instruction stream (1: the scalar core)
    instruction_set: str = "scalar"
    campaign: Campaign | None = None

    def plot(self) -> dict:
        """The campaign's figures (matplotlib Figures by file name), as the command line writes them."""
        return campaign_figures(self.runs, self.summary, self.campaign)

    def _repr_html_(self) -> str:
        from aerialmanip_cg.notebook import campaign_html

        return campaign_html(self)


def identity() -> dict[str, str]:
    """What a process runs: the package version and the hash of the compiled C."""
    from aerialmanip_cg import __version__

    return {"version": __version__, "code_hash": _core.code_hash()}


# The run table's columns of each run's initial state x0 (docs/paper_notes.md layout).
INITIAL_COLUMNS = tuple(f"x0.{name}" for name in LAYOUTS["state"])


def columns(campaign: Campaign) -> list[str]:
    return ["run", *campaign.parameters, *INITIAL_COLUMNS, "status", "t_stop", *METRICS, "margin", "failed"]


def run_setup(campaign: Campaign, run: int, values: dict[str, float]) -> tuple[Scenario, np.ndarray]:
    """Run `run`'s scenario, from its dispersed values (and its own sensing noise seed), and its
    initial state (uncertainty.seeded)."""
    return seeded(campaign.scenario_for(values, run=run), campaign.seed, run)


def run_one(campaign: Campaign, run: int, values: dict[str, float]) -> dict:
    """One run on the scalar core, for its row of the table (metrics computed in C, no trajectory kept)."""
    return run_lanes(campaign, range(run, run + 1), [values], 1)[0]


def run_chunk(
    campaign: Campaign, chunk: Chunk, code_hash: str, lanes: int = 1, stop: Stop | None = None
) -> pd.DataFrame:
    """The rows of one chunk, on the scalar core or the lane core of `lanes`; on a worker too,
    which checks it runs the caller's C and has that core."""
    if _core.code_hash() != code_hash:
        raise CampaignError(
            f"this worker's aerialmanip-cg was built from other C (code hash {_core.code_hash()[:12]}, "
            f"the campaign's {code_hash[:12]}): install the same version everywhere"
        )
    if lanes > 1 and lanes not in lane_cores():
        raise CampaignError(f"this worker has no {lanes}-lane core: run the campaign with --lanes 1")
    values = values_of(campaign, chunk.unit)
    runs = range(chunk.start, chunk.stop)
    rows = []
    batch = LANE_BATCH * lanes if lanes > 1 else 1
    for start in range(0, len(runs), batch):
        if stop is not None and stop.is_set():
            raise Interrupted
        part = runs[start : start + batch]
        rows += run_lanes(campaign, part, values[start : start + batch], lanes, stop)
    return pd.DataFrame(rows, columns=columns(campaign))


def _row(campaign: Campaign, run: int, values: dict[str, float], x0: np.ndarray, state: dict) -> dict:
    m = metrics(state)
    status = STATUS_NAMES[state["code"]]
    return {
        "run": run,
        **values,
        **dict(zip(INITIAL_COLUMNS, map(float, x0[: len(INITIAL_COLUMNS)]), strict=True)),
        "status": status,
        "t_stop": state["t"],
        **m,
        "margin": margin_of(m, campaign.failure),
        "failed": campaign.failed(status, m),
    }


def run_lanes(
    campaign: Campaign, runs: range, values: list[dict[str, float]], lanes: int, stop: Stop | None = None
) -> list[dict]:
    """Rows of runs on the lane core of `lanes` (1: the scalar core), in order (runs.run_states)."""
    setups = [run_setup(campaign, run, v) for run, v in zip(runs, values, strict=True)]
    states = run_states(setups, lanes, stop)
    return [
        _row(campaign, run, v, setup[1], st) for run, v, setup, st in zip(runs, values, setups, states, strict=True)
    ]


def pilot_chunk_size(campaign: Campaign, lanes: int = 1) -> int:
    """Runs per chunk for about CHUNK_SECONDS of work, from the time of one run (of one lane
    group on the lane core)."""
    n = min(campaign.runs, lanes)
    values = values_of(campaign, unit_design(campaign, 0, n))
    start = time.perf_counter()
    if lanes > 1:
        run_lanes(campaign, range(n), values, lanes)
    else:
        run_one(campaign, 0, values[0])
    per_run = max(time.perf_counter() - start, 1e-6) / n
    return int(min(MAX_CHUNK, max(1, round(CHUNK_SECONDS / per_run))))


def make_chunks(campaign: Campaign, size: int, skip: set[int]) -> Iterator[Chunk]:
    """The chunks still to run, each with its design made when it is reached."""
    for k in range(math.ceil(campaign.runs / size)):
        if k not in skip:
            start, stop = k * size, min(campaign.runs, (k + 1) * size)
            yield Chunk(k, start, stop, unit_design(campaign, start, stop))


# Runs whose scenarios are built before a fresh campaign replaces an earlier one's files.
CHECKED_DRAWS = 1000
# Chunks queued per worker beyond the one it runs: enough to keep it busy, few enough that the
# memory of a campaign does not grow with its number of runs.
IN_FLIGHT_PER_WORKER = 2


def _bounded(submit, chunks: Iterator[Chunk], limit: int, wait_any) -> Iterator[tuple[Chunk, object]]:
    """Keep at most limit chunks submitted; yield (chunk, finished future) as they finish."""
    pending = {}
    for chunk in itertools.islice(chunks, limit):
        pending[submit(chunk)] = chunk
    while pending:
        for future in wait_any(list(pending)):
            chunk = pending.pop(future)
            for more in itertools.islice(chunks, 1):
                pending[submit(more)] = more
            yield chunk, future


def _on_threads(
    campaign: Campaign, chunks: Iterator[Chunk], workers: int | None, lanes: int
) -> Iterator[tuple[Chunk, pd.DataFrame]]:
    stop = Stop()
    code = _core.code_hash()
    n = workers or os.cpu_count() or 1
    pool = ThreadPoolExecutor(max_workers=n, thread_name_prefix="amcg-campaign")

    def wait_any(futures):
        return wait(futures, return_when=FIRST_COMPLETED).done

    try:
        submit = lambda c: pool.submit(run_chunk, campaign, c, code, lanes, stop)  # noqa: E731
        for chunk, future in _bounded(submit, chunks, n * (1 + IN_FLIGHT_PER_WORKER), wait_any):
            yield chunk, future.result()
    finally:
        stop.set()  # a Ctrl-C or an error: running chunks end at their next run, queued ones never start
        pool.shutdown(wait=True, cancel_futures=True)


def check_workers(client: "distributed.Client") -> None:
    """Every Dask worker must run the same package and C as this process."""
    mine = identity()
    theirs = client.run(identity)
    if not theirs:
        raise CampaignError("the Dask cluster has no workers")
    for address, ident in sorted(theirs.items()):
        if ident != mine:
            raise CampaignError(
                f"Dask worker {address} runs aerialmanip-cg {ident['version']} built from code "
                f"{ident['code_hash'][:12]}; this process runs {mine['version']} ({mine['code_hash'][:12]}): "
                "install the same version on every worker"
            )


def _on_dask(campaign: Campaign, chunks: Iterator[Chunk], client, lanes: int) -> Iterator[tuple[Chunk, pd.DataFrame]]:
    from distributed import wait as dask_wait

    check_workers(client)
    # Each worker serves the pairs this process loaded from the build cache, built there when it
    # has none, with the same key, before the campaign (whose gains are those pairs') reaches it.
    client.run(pairs.check_served, pairs.served_specs())
    shared = client.scatter(campaign, broadcast=True)
    code = _core.code_hash()
    n = max(1, sum(client.nthreads().values()))
    submitted = []

    def submit(chunk):
        future = client.submit(run_chunk, shared, chunk, code, lanes, pure=False)
        submitted.append(future)
        return future

    def wait_any(futures):
        return dask_wait(futures, return_when="FIRST_COMPLETED").done

    try:
        for chunk, future in _bounded(submit, chunks, n * (1 + IN_FLIGHT_PER_WORKER), wait_any):
            yield chunk, future.result()
    finally:
        client.cancel([f for f in submitted if not f.done()])


def _metadata(campaign: Campaign, chunk_size: int, backend: str, lanes: tuple[int, str]) -> dict:
    return {
        "campaign_file": campaign.path,
        "campaign": campaign.resolved(),
        "spec_hash": campaign.spec_hash(),
        **identity(),
        # Vector units round the last bits differently from the scalar core and from each other.
        "lanes": lanes[0],
        "instruction_set": lanes[1],
        "chunk_size": chunk_size,
        "chunks": math.ceil(campaign.runs / chunk_size),
        "backend": backend,
        "seeds": {
            "initial_state": f"SeedSequence({campaign.seed}, spawn_key=(run, 0))",
            "dispersions": {
                "random": f"SeedSequence({campaign.seed}, spawn_key=(run, 1))",
                "sobol": "point `run` of one scrambled Sobol' sequence",
                "lhs": "row `run` of one Latin hypercube",
            }[campaign.sampling],
        },
    }


def part_identity(campaign: Campaign, chunk_size: int, chunk: int, spec_hash: str | None = None) -> dict:
    """What a part of chunk `chunk` carries in its metadata (storage.write_part); spec_hash, the
    campaign's, when the caller has it already."""
    start = chunk * chunk_size
    return {
        "spec_hash": spec_hash or campaign.spec_hash(),
        "chunk_size": chunk_size,
        "chunk": chunk,
        "runs": [start, min(campaign.runs, start + chunk_size)],
    }


def read_metadata(out: Path) -> dict:
    """out/campaign.json, checked: a table with every key this module reads, of the right type."""
    try:
        meta = storage.read_json(out / "campaign.json")
    except (OSError, ValueError) as exc:
        raise CampaignError(f"{out}: not a campaign folder (campaign.json: {exc})") from None
    if not isinstance(meta, dict):
        raise CampaignError(f"{out}/campaign.json: not a campaign record (a JSON object), got {type(meta).__name__}")
    kinds = {"campaign": dict, "campaign_file": str, "spec_hash": str, "code_hash": str, "chunk_size": int}
    for key, kind in kinds.items():
        value = meta.get(key)
        if not isinstance(value, kind) or isinstance(value, bool):
            raise CampaignError(f"{out}/campaign.json: '{key}' is missing or not a {kind.__name__}: damaged record")
    lanes = meta.get("lanes", 1)
    if not 1 <= meta["chunk_size"] <= MAX_RUNS or not isinstance(lanes, int) or not 1 <= lanes <= 64:
        raise CampaignError(f"{out}/campaign.json: 'chunk_size' or 'lanes' out of range: damaged record")
    return meta


def _prepare_out(out: Path, campaign: Campaign, resume: bool) -> tuple[int | None, int | None, set[int]]:
    """Check the output folder (run_campaign has made sure it is one); with resume, returns the
    chunk size and lanes to keep and the finished chunks (each part checked against the
    campaign). Deletes nothing."""
    if not resume:
        return None, None, set()
    if not (out / "campaign.json").exists():
        raise CampaignError(f"{out}: nothing to resume (no campaign.json)")
    meta = read_metadata(out)
    if meta["spec_hash"] != campaign.spec_hash():
        raise CampaignError(f"{out}: the campaign there differs from {campaign.path}: refusing to resume")
    if meta["code_hash"] != _core.code_hash():
        raise CampaignError(f"{out}: the campaign there ran other C (code hash differs): refusing to resume")
    size = meta["chunk_size"]
    spec_hash = campaign.spec_hash()
    done = storage.finished_chunks(out, lambda k: part_identity(campaign, size, k, spec_hash))
    return size, meta.get("lanes", 1), done


def _clear(out: Path) -> None:
    """A fresh campaign replaces an earlier one's outputs, and nothing else."""
    storage.remove_parts(out)
    for name in ("campaign.json", "summary.json", *FIGURE_NAMES):
        (out / name).unlink(missing_ok=True)


def _check_draws(campaign: Campaign, n: int) -> None:
    """The first n runs' scenarios build: a bad combination of draws is named before any file changes."""
    for run, values in enumerate(values_of(campaign, unit_design(campaign, 0, min(n, campaign.runs)))):
        run_setup(campaign, run, values)


def run_campaign(
    campaign: Campaign,
    *,
    workers: int | None = None,
    client: "distributed.Client | None" = None,
    out: str | Path | None = None,
    progress: bool = False,
    chunk_size: int | None = None,
    resume: bool = False,
    figures: bool = True,
    lanes: int | None = None,
) -> CampaignResult:
    """All runs of a campaign; with out, the folder of docs/campaigns.md.

    workers: local threads (default: one per core); client: a distributed.Client, which runs
    the chunks on its workers instead. chunk_size: runs per chunk (default: about a second).
    resume: run only the chunks missing from out, with the chunk size and lanes recorded there.
    lanes: runs advanced at once by the lane core (None: the widest this machine has; 1: the
    scalar core).
    """
    out = Path(out) if out is not None else None
    if out is None:
        if resume:
            raise CampaignError("resume needs the output folder of the interrupted campaign")
        return _run(campaign, None, workers, client, progress, chunk_size, False, figures, lanes)
    if out.exists() and not out.is_dir():
        raise CampaignError(f"{out}: the output path exists and is not a folder")
    with storage.lock(out):
        return _run(campaign, out, workers, client, progress, chunk_size, resume, figures, lanes)


def _run(campaign, out, workers, client, progress, chunk_size, resume, figures, lanes) -> CampaignResult:
    done: set[int] = set()
    if out is not None:
        kept, kept_lanes, done = _prepare_out(out, campaign, resume)
        chunk_size = kept or chunk_size
        lanes = kept_lanes or lanes
    if chunk_size is not None and (isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1):
        raise CampaignError(f"chunk_size must be a positive integer, got {chunk_size!r}")
    lane_choice = lane_plan(campaign, lanes)
    _check_draws(campaign, CHECKED_DRAWS)
    chunk_size = chunk_size or pilot_chunk_size(campaign, lane_choice[0])
    backend = "dask" if client is not None else "threads"
    if out is not None and not resume:
        _clear(out)  # everything is checked: only now do the earlier campaign's files go
        storage.write_json(out / "campaign.json", _metadata(campaign, chunk_size, backend, lane_choice))
    chunks = make_chunks(campaign, chunk_size, done)
    spec_hash = campaign.spec_hash()
    parts: dict[int, pd.DataFrame] = {}
    runs_done = sum(min(campaign.runs, (k + 1) * chunk_size) - k * chunk_size for k in done)
    bar = _progress(progress, campaign.runs, runs_done)
    failures = 0
    try:
        n = lane_choice[0]
        if client is not None:
            stream = _on_dask(campaign, chunks, client, n)
        else:
            stream = _on_threads(campaign, chunks, workers, n)
        for chunk, table in stream:
            if out is not None:
                identity = part_identity(campaign, chunk_size, chunk.index, spec_hash)
                storage.write_part(out, chunk.index, table, identity)
            else:
                parts[chunk.index] = table
            failures += int(table["failed"].sum())
            if bar is not None:
                bar.update(len(table))
                bar.set_postfix(failures=failures, refresh=False)
    finally:
        if bar is not None:
            bar.close()
    table = storage.read_parts(out) if out is not None else _concat(parts, campaign)
    if len(table) != campaign.runs:
        raise CampaignError(f"{out}: the run table holds {len(table)} runs, the campaign {campaign.runs}")
    summary = summarize(table, campaign)
    if out is not None:
        storage.write_json(out / "summary.json", summary)
        if figures:
            write_campaign_figures(table, summary, campaign, out)
    return CampaignResult(
        runs=table, summary=summary, out=out, lanes=lane_choice[0], instruction_set=lane_choice[1], campaign=campaign
    )


def _concat(parts: dict[int, pd.DataFrame], campaign: Campaign) -> pd.DataFrame:
    if not parts:
        return pd.DataFrame(columns=columns(campaign))
    return pd.concat([parts[k] for k in sorted(parts)], ignore_index=True)


def _progress(enabled: bool, total: int, initial: int):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="run", file=sys.stderr, dynamic_ncols=True, smoothing=0.1)


def load_run(out_dir: str | Path) -> Campaign:
    """The campaign recorded in out_dir/campaign.json, as it was run."""
    out = Path(out_dir)
    meta = read_metadata(out)
    spec = dict(meta["campaign"])
    text = spec.pop("scenario_toml", None)
    if not isinstance(text, str):
        raise CampaignError(f"{out}/campaign.json: 'campaign.scenario_toml' is missing: damaged or older record")
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"{out}/campaign.json: the recorded scenario is not TOML ({exc})") from None
    campaign = parse_campaign(spec, meta["campaign_file"], document=document)
    if campaign.spec_hash() != meta["spec_hash"]:
        raise CampaignError(f"{out}: campaign.json does not reproduce its own spec hash")
    return campaign


# The largest results.npz a replay writes (a 10,000 s run at every step would be about 1 GB).
MAX_REPLAY_BYTES = 256 << 20


def replay(out_dir: str | Path, run: int, output_every: int = 1) -> Result:
    """Run `run` of the campaign in out_dir again, recording every output_every-th step."""
    campaign = load_run(out_dir)
    if not 0 <= run < campaign.runs:
        raise CampaignError(f"{out_dir}: run {run} is not in 0..{campaign.runs - 1}")
    scenario, x0 = run_setup(campaign, run, values_of(campaign, unit_design(campaign, run, run + 1))[0])
    suffix = f"-run{run}"
    name = scenario.name[: 100 - len(suffix)] + suffix
    fixed = replace(scenario, name=name, initial=InitialState(nominal=x0))
    rows = plan(fixed, output_every=output_every).rows
    if rows * ROW_BYTES > MAX_REPLAY_BYTES:
        fit = math.ceil(rows * ROW_BYTES / MAX_REPLAY_BYTES) * output_every
        raise CampaignError(
            f"replaying run {run} records {rows:,} rows ({rows * ROW_BYTES / 2**20:,.0f} MiB), more than "
            f"{MAX_REPLAY_BYTES >> 20} MiB: use --output-every {fit}"
        )
    return simulate(fixed, output_every=output_every)
