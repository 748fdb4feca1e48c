"""Run one recipe over many clips on Dask: plan, stream clips to the workers, write each
output atomically as it comes back, and report.

The client reads every clip and sends its bytes (workers share no disk with it); at most a
few clips per worker are in flight, so memory stays flat for a library of any size. The
client alone writes outputs (temporary file, fsync, rename) and the manifest line after
each, so a killed worker or client never leaves a half-written output: Dask retries a task
whose worker died and reports it failed when it cannot.
"""

from __future__ import annotations

import contextlib
import logging
import os
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

from ..core.threads import SINGLE_THREAD_ENV
from .inputs import Clip, check_no_overwrite, discover
from .manifest import Manifest, recipe_hash, sha256
from .progress import Progress
from .report import CANCELLED, FAILED, OK, PLANNED, SKIPPED, ClipResult, Report
from .task import RecipePlugin, one_line, run_clip

#: clips in flight per worker thread: one running, one waiting, so no worker idles
IN_FLIGHT_PER_THREAD = 2
#: the local cluster's HTTP server on any free port: 8787 may be another cluster's
LOCAL_ANY_PORT = "127.0.0.1:0"


@dataclass
class Job:
    """A validated batch: the recipe (rectify override applied), its non-base sources as
    bytes, the recipe's hash, the clips and the output folder."""

    recipe: dict
    sources: dict[str, bytes]
    recipe_sha: str
    clips: list[Clip]
    out_dir: Path
    base: bytes = b""  # the recipe's own base clip: the rig its joint names are of


def default_workers() -> int:
    """One worker process per core this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def prepare(recipe, inputs, out_dir, rectify: bool | None = None) -> Job:
    """Validate everything before any work: the recipe (a path or a dict), the inputs and
    that no output would overwrite an input. Raises ValueError (RecipeError, BVHError)."""
    from .. import __version__
    from ..core.document.recipe import load_recipe

    valid = load_recipe(recipe)
    if rectify is not None:
        valid["rectify"]["enabled"] = bool(rectify)
    base = valid["base"]
    paths = {n: Path(s["path"]) for n, s in valid["sources"].items()}
    sources = {n: p.read_bytes() for n, p in paths.items() if n != base}
    hashes = {n: sha256(b) for n, b in sources.items()}
    base_bytes = paths[base].read_bytes()
    # The base's rig decides how the recipe's joint names reach other rigs; its motion not.
    hashes[f"{base} (rig)"] = sha256(_hierarchy(base_bytes))
    out_dir = Path(out_dir)
    clips = discover(list(inputs), out_dir)
    protected = list(paths.values())
    if not isinstance(recipe, dict):
        protected.append(Path(recipe))
    check_no_overwrite(clips, out_dir, protected)
    sha = recipe_hash(valid, base, hashes, __version__)
    return Job(valid, sources, sha, clips, out_dir, base_bytes)


def _hierarchy(bvh: bytes) -> bytes:
    """A BVH file's skeleton part (all of it when it has no MOTION line)."""
    return bvh.split(b"MOTION", 1)[0]


def run_batch(
    recipe,
    inputs,
    out_dir,
    client=None,
    *,
    rectify: bool | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    dry_run: bool = False,
    progress: bool | None = False,
    on_result=None,
    stop=None,
) -> Report:
    """Apply ``recipe`` to every clip of ``inputs``, writing under ``out_dir``.

    ``client``: a distributed.Client to use (left open); else a Client of ``scheduler``
    (an address) or of a LocalCluster of ``workers`` processes (default: one per core).
    ``progress``: True for progress output on stderr, None for a bar only on a terminal
    (plain lines otherwise), False for none. ``on_result(ClipResult)`` after each clip.
    ``stop()``: asked before each clip is sent; once True no more are, the clips in flight
    finish and are written, and the rest are reported as cancelled.
    The report is also written as CSV and JSON in ``out_dir`` (not on a dry run).
    """
    job = prepare(recipe, inputs, out_dir, rectify)
    options = {"workers": workers, "scheduler": scheduler, "resume": resume}
    options |= {"dry_run": dry_run, "progress": progress, "on_result": on_result, "stop": stop}
    return run_job(job, client, **options)


def run_job(
    job: Job,
    client=None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    dry_run: bool = False,
    progress: bool | None = False,
    on_result=None,
    stop=None,
) -> Report:
    """:func:`run_batch` of a batch already checked by :func:`prepare` (the window checks
    before it opens its progress dialog, then runs what it checked)."""
    manifest = Manifest(job.out_dir) if resume else None
    if dry_run:
        return _dry_run(job, manifest)
    start = time.perf_counter()
    with _connect(client, scheduler, workers) as dask_client:
        n_workers = len(dask_client.nthreads())
        results = _run_on(dask_client, job, manifest, progress, on_result, stop)
    order = {str(c.path): i for i, c in enumerate(job.clips)}
    results.sort(key=lambda r: order[r.input])
    repaired = bool(job.recipe["rectify"]["enabled"])
    report = Report(results, time.perf_counter() - start, n_workers, repaired)
    report.write(job.out_dir)
    return report


def _dry_run(job: Job, manifest: Manifest | None) -> Report:
    results = []
    for clip in job.clips:
        status = PLANNED
        if manifest is not None and _up_to_date(manifest, job, clip):
            status = SKIPPED
        results.append(ClipResult(str(clip.path), str(clip.output(job.out_dir)), status))
    return Report(results)


def _up_to_date(manifest: Manifest, job: Job, clip: Clip) -> bool:
    try:
        data = clip.path.read_bytes()
    except OSError:
        return False
    return manifest.up_to_date(clip.rel.as_posix(), sha256(data), job.recipe_sha)


@contextlib.contextmanager
def _connect(client, scheduler: str | None, workers: int | None):
    """The Dask client to run on: the caller's, one of ``scheduler``, or a local cluster's."""
    if client is not None:
        yield client
        return
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            # waits distributed.comm.timeouts.connect (Dask's config, 30 s by default)
            remote = Client(scheduler)
        except OSError as exc:
            raise ValueError(f"{scheduler}: cannot reach the Dask scheduler ({exc})") from None
        with remote:
            yield remote
        return
    cluster = LocalCluster(
        n_workers=workers or default_workers(),
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=LOCAL_ANY_PORT,
        silence_logs=logging.ERROR,
        env=SINGLE_THREAD_ENV,
    )
    with cluster, Client(cluster) as local:
        yield local


def _run_on(dask_client, job: Job, manifest, progress, on_result, stop) -> list[ClipResult]:
    """Every clip through ``dask_client`` with the recipe's plugin registered meanwhile."""
    name = f"eqapp-batch-{uuid.uuid4().hex[:12]}"
    plugin = RecipePlugin(name, job.recipe, job.sources, job.base)
    dask_client.register_plugin(plugin, name=name)
    bar = Progress(len(job.clips), bar=progress) if progress is not False else None
    try:
        return _stream(dask_client, name, job, manifest, bar, on_result, stop)
    finally:
        if bar is not None:
            bar.close()
        with contextlib.suppress(Exception):  # a closed or lost cluster keeps nothing anyway
            dask_client.unregister_worker_plugin(name)


def _stream(
    dask_client, name: str, job: Job, manifest, bar, on_result, stop=None
) -> list[ClipResult]:
    from distributed import as_completed

    out = Manifest(job.out_dir) if manifest is None else manifest
    results: list[ClipResult] = []

    def finish(result: ClipResult) -> None:
        results.append(result)
        if bar is not None:
            bar.update(result)
        if on_result is not None:
            on_result(result)

    todo = iter(job.clips)
    flying: dict = {}
    done = as_completed()

    def submit_next() -> None:
        if stop is not None and stop():
            return
        for clip in todo:
            submitted = _submit(dask_client, name, job, clip, manifest)
            if isinstance(submitted, ClipResult):
                finish(submitted)  # skipped, or unreadable
                continue
            flying[submitted[0]] = (clip, submitted[1])
            done.add(submitted[0])
            return

    window = max(1, sum(dask_client.nthreads().values())) * IN_FLIGHT_PER_THREAD
    for _ in range(window):
        submit_next()
    for future in done:
        clip, input_sha = flying.pop(future)
        finish(_collect(future, clip, input_sha, job, out))
        future.release()
        submit_next()
    for clip in todo:  # left unsent by stop()
        finish(ClipResult(str(clip.path), str(clip.output(job.out_dir)), CANCELLED))
    return results


def _submit(dask_client, name: str, job: Job, clip: Clip, manifest):
    """(future, input hash) of the clip's task, or a ClipResult when there is none to run."""
    rel = clip.rel.as_posix()
    output = str(clip.output(job.out_dir))
    try:
        data = clip.path.read_bytes()
    except OSError as exc:
        return ClipResult(str(clip.path), output, FAILED, f"cannot read: {exc.strerror or exc}")
    input_sha = sha256(data)
    if manifest is not None and manifest.up_to_date(rel, input_sha, job.recipe_sha):
        return ClipResult(str(clip.path), output, SKIPPED)
    key = f"eqapp-clip-{rel}-{uuid.uuid4().hex[:8]}"
    return dask_client.submit(run_clip, name, rel, data, key=key, pure=False), input_sha


def _collect(future, clip: Clip, input_sha: str, job: Job, manifest: Manifest) -> ClipResult:
    """The clip's result, its output written atomically and recorded in the manifest."""
    from ..core.motion.atomic import atomic_write_bytes

    output = clip.output(job.out_dir)
    row = ClipResult(str(clip.path), str(output), FAILED)
    try:
        result = future.result()
    except Exception as exc:  # the worker died too often (KilledWorker), or was lost
        row.error = one_line(exc)
        return row
    row.seconds = result["seconds"]
    if result["status"] != OK:
        row.error = result["error"]
        return row
    try:
        output.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(output, result["output"])  # the worker's bytes, as they are
    except OSError as exc:
        row.error = f"cannot write {output}: {exc.strerror or exc}"
        return row
    manifest.record(clip.rel.as_posix(), input_sha, job.recipe_sha, sha256(result["output"]))
    row.status, row.frames = OK, result["frames"]
    row.before, row.after = result["before"], result["after"]
    row.notes = list(result.get("notes", ()))
    return row
