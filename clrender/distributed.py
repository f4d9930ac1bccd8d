"""Sweeps, frame sequences and large images on Dask (``clrender render-many``).

The client loads and validates every scene, then ships each one to the
cluster as a small task whose result the scheduler can recompute, so that a
worker dying mid-task loses nothing: its tasks, and the scene copies it held,
are redone elsewhere.  Each render task runs on its worker's own OpenCL
device (:func:`clrender.render.get_renderer` in the worker process) and sends
back pixels; the client writes every output file the moment it is complete,
plus ``manifest.json``, so an interrupted sweep keeps what it finished and
``--resume`` continues it.  Images larger than ``--tile`` are split into
tiles rendered by different workers; ``Renderer.render(region=...)`` makes
each tile bit-identical to the same pixels of the whole render, so the
stitched file equals a single-device render.

Without ``--scheduler`` an embedded LocalCluster is started (one single-thread
worker process per core); ``--workers 0`` renders inline, with no Dask at all.

The engine (:class:`Task`, :class:`Shared`, :func:`run_tasks`,
:func:`open_client`, :class:`Manifest`) is not specific to images:
``clrender bench`` maps its sweep records over the same cluster with it.
"""
from __future__ import annotations

import argparse
import asyncio
import hashlib
import json
import logging
import os
import socket
import sys
import time
import traceback
import uuid
import warnings
from collections import Counter
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Optional

import numpy as np

from clrender.errors import ClrenderError, DeviceError, OptionError
from clrender import __version__
from clrender.render import get_renderer
from clrender.output import write_image
from clrender.cli.args import load_scene_with_overrides, parse_size, shading_overrides, add_device_arguments, add_shading_arguments
from clrender.options import ShadingOptions, check_options, check_size
from clrender.camerapath import load_camera_path
from clrender.devices import select_device_index

DEFAULT_TILE = 256
RETRIES = 2
"""Retries of a task that raised (not a user error) before it is reported as failed.  A task whose
worker died is rescheduled by Dask itself, up to ``distributed.scheduler.allowed-failures`` times."""

MANIFEST = "manifest.json"
_SAVE_INTERVAL_S = 0.5  # the manifest is rewritten at most this often (and always at the end)


# ---------------------------------------------------------------- the cluster


def add_cluster_arguments(p: argparse.ArgumentParser, resume: bool = True) -> None:
    """--scheduler, --workers (and --resume) for every command that runs on Dask."""
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running Dask scheduler, e.g. tcp://host:8786 (default: an embedded LocalCluster)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the embedded LocalCluster (default: one per core; 0: run inline)")
    p.add_argument("--force", action="store_true",
                   help=f"allow --workers beyond {WORKERS_PER_CORE} per core")
    if resume:
        p.add_argument("--resume", action="store_true",
                       help="skip what the output folder's manifest.json records as finished "
                            "(and whose file still loads with the right shape)")


WORKERS_PER_CORE = 4
"""--workers beyond this many per core is refused without --force: each worker is a process with its
own OpenCL context and compiled programs, so a thousand of them on two cores start for minutes."""


def max_workers() -> int:
    """The most --workers allowed without --force."""
    return WORKERS_PER_CORE * (os.cpu_count() or 1)


def check_workers(workers: Optional[int], force: bool = False) -> None:
    """Refuse a negative --workers, and (unless ``force``) more than :func:`max_workers`."""
    if workers is None:
        return
    if workers < 0:
        raise OptionError(f"--workers {workers}: expected 0 (inline) or a positive number")
    if workers > max_workers() and not force:
        raise OptionError(f"--workers {workers}: more than {WORKERS_PER_CORE} per core ({max_workers()} on "
                          f"{os.cpu_count() or 1} cores) would spend minutes starting processes; "
                          f"add --force to start them anyway")


def machine_cores() -> int:
    """The cores this process may run on (the affinity mask, not the machine's total)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _pocl_thread_env(n_workers: int) -> dict:
    """Cap each worker's PoCL CPU threads so n_workers processes do not oversubscribe the cores."""
    threads = str(max(1, machine_cores() // max(1, n_workers)))
    names = ("POCL_MAX_PTHREAD_COUNT", "POCL_CPU_MAX_CU_NUM")  # PoCL < 4 reads the first, newer the second
    return {name: threads for name in names if name not in os.environ}


def _import_dask():
    try:
        import dask.distributed as dd
    except ImportError:
        raise OptionError("running on Dask needs dask.distributed: pip install 'clrender[dask]' "
                          "(or --workers 0 to render inline)") from None
    return dd


@contextmanager
def open_client(scheduler: Optional[str] = None, workers: Optional[int] = None, *, device=None,
                dashboard_address: str = ":8787", quiet: bool = False):
    """A Dask client for ``scheduler``, or for an embedded LocalCluster, or None (inline).

    Parameters
    ----------
    scheduler : str, optional
        A running scheduler's address (``tcp://host:8786``).  None starts a LocalCluster.
    workers : int, optional
        The LocalCluster's worker processes (one thread each); default one per core.
        0 yields None: the caller renders inline.
    device : int or str, optional
        The device each worker renders on (default: the worker's CLRENDER_DEVICE or best device);
        used to check the workers before any task runs.
    dashboard_address : str
        Where the embedded cluster serves its dashboard (":0": any free port).
    quiet : bool
        No lines about the cluster on stderr.

    Yields
    ------
    dask.distributed.Client or None
    """
    if scheduler is not None and workers is not None:
        raise OptionError("--workers sizes the embedded cluster; with --scheduler the cluster's own "
                          "workers run the tasks")
    check_workers(workers, force=True)  # the command line's cap is checked by its command
    if scheduler is None and workers == 0:
        yield None
        return
    dd = _import_dask()
    with _cluster(dd, scheduler, workers, dashboard_address) as client:
        _check_workers(client, device, scheduler, quiet)
        yield client


@contextmanager
def _cluster(dd, scheduler, workers, dashboard_address):
    """The Client, connected to ``scheduler`` or to a LocalCluster it owns and closes."""
    if scheduler is not None:
        try:
            client = dd.Client(scheduler, timeout="20s")
        except (OSError, TimeoutError, ValueError) as err:
            raise OptionError(f"--scheduler {scheduler}: cannot connect ({err})") from None
        with client:
            yield client
        return
    n = workers or machine_cores()
    with dd.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                         dashboard_address=dashboard_address, silence_logs=logging.ERROR,
                         env=_pocl_thread_env(n), preload=[_IGNORE_CTRL_C]) as cluster, \
            dd.Client(cluster) as client:
        yield client


_IGNORE_CTRL_C = "import signal; signal.signal(signal.SIGINT, signal.SIG_IGN)"
"""A worker preload: Ctrl-C reaches the embedded workers too (one process group); the client
alone handles it (keeps the manifest, closes the cluster) instead of every worker printing a traceback."""


@contextmanager
def cluster_from_args(args):
    """:func:`open_client` for a command's --scheduler, --workers and --device flags."""
    with open_client(getattr(args, "scheduler", None), getattr(args, "workers", None),
                     device=getattr(args, "device", None)) as client:
        yield client


def _worker_info(device) -> dict:
    """Run on each worker before any task: its clrender version and OpenCL device, or why it has none."""

    try:
        return {"clrender": __version__, "device": get_renderer(device).device_label}
    except ClrenderError as err:
        return {"clrender": __version__, "error": str(err)}


def _check_workers(client, device, scheduler, quiet: bool) -> None:
    """Say where the tasks will run (and the dashboard); fail early if a worker cannot run clrender."""
    try:
        infos = client.run(_worker_info, device)
    except Exception as err:  # the worker could not even import clrender (it is not installed there)
        raise DeviceError(f"{scheduler or 'the Dask cluster'}: a worker cannot run clrender "
                          f"({type(err).__name__}: {err}); every worker needs clrender and an "
                          f"OpenCL device") from None
    errors = [i["error"] for i in infos.values() if "error" in i]
    if infos and len(errors) == len(infos):  # no worker can render: one error for the command
        raise DeviceError(f"{scheduler or 'the Dask cluster'}: no worker has the device: {errors[0]}")
    if quiet:
        return
    devices = sorted({i["device"] for i in infos.values() if "device" in i})
    print(f"dask: {len(infos)} workers at {client.scheduler.address}, devices: "
          f"{'; '.join(devices) or 'none yet'}", file=sys.stderr)
    for address, info in sorted(infos.items()):
        if "error" in info:
            print(f"dask: warning: worker {address}: {info['error']}", file=sys.stderr)
    if "dashboard" in client.scheduler_info().get("services", {}) and client.run_on_scheduler(_has_bokeh):
        print(f"dask: dashboard {client.dashboard_link}", file=sys.stderr)


def _has_bokeh() -> bool:
    """Whether the scheduler can draw its dashboard (without bokeh it serves only a notice)."""
    import importlib.util

    return importlib.util.find_spec("bokeh") is not None


# ---------------------------------------------------------------- the engine


@dataclass(eq=False)
class Shared:
    """A task argument that several tasks share (a scene): sent to the cluster once per run.

    It travels as a task of its own, so the scheduler can recompute it when the
    workers holding it die (scattered data would be lost with them).
    """

    value: Any


@dataclass(eq=False)
class Task:
    """One unit of cluster work: ``fn(*args)`` -> dict, run on a worker.

    ``fn`` must be a module-level function (workers import it by name) that
    returns a dict; a :class:`ClrenderError` it raises becomes the record
    ``{"error": message, "error_type": name}``.  An argument that is a
    :class:`Shared` is its value; one that is an earlier Task is that task's
    result (Dask runs them in order, e.g. a reference before the records
    compared with it); if that result is an error record, this task is not
    run and fails with it.  ``key`` names the task in the dashboard; ``meta``
    is the caller's own bookkeeping and is not sent.
    """

    key: str
    fn: Callable[..., dict]
    args: tuple
    meta: Any = None


class TaskFailed(RuntimeError):
    """A task's unexpected exception, as a message that survives pickling (pyopencl's errors do not)."""

    def __str__(self) -> str:
        return str(self.args[0])


def _guarded(fn, needs: tuple, *args) -> dict:
    """Run a task; bad input is a result (an error record), not an exception to retry.

    ``needs`` are the positions of ``args`` that are other tasks' results.
    """
    for i in needs:
        if "error" in args[i]:
            return {"error": f"not run: it needs a result that failed ({args[i]['error']})",
                    "error_type": "DependencyFailed"}
    try:
        return fn(*args)
    except ClrenderError as err:
        return {"error": str(err), "error_type": type(err).__name__}
    except Exception as err:  # Dask retries it; what reaches the client must unpickle and say what it was
        raise TaskFailed(f"{type(err).__name__}: {err}", traceback.format_exc()) from None


def _value(x):
    """The task that hands a Shared value to the tasks depending on it."""
    return x


def _internal_error(err: BaseException, tb: str) -> dict:
    if isinstance(err, TaskFailed):  # the worker's own exception and traceback
        text, tb = str(err), err.args[1]
    else:
        text = f"{type(err).__name__}: {err}"
    return {"error": f"internal error: {text}", "error_type": text.split(":")[0], "internal": True,
            "traceback": tb}


def _progress(total: int, desc: str, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="task", disable=not enabled, file=sys.stderr,
                dynamic_ncols=True)


def _check_order(tasks: list[Task]) -> Counter:
    """How many tasks use each Shared value or Task (by id); a Task must come before its users."""
    seen, users = set(), Counter()
    for task in tasks:
        for a in task.args:
            if isinstance(a, Task) and id(a) not in seen:
                raise ValueError(f"task {task.key!r} needs task {a.key!r}, which is not listed before it")
            if isinstance(a, (Shared, Task)):
                users[id(a)] += 1
        seen.add(id(task))
    return users


def run_tasks(client, tasks: Iterable[Task], *, retries: int = RETRIES, progress: bool = True,
              desc: str = "tasks") -> Iterator[tuple[Task, dict]]:
    """Run ``tasks`` on the cluster (or inline when ``client`` is None); yield each as it finishes.

    Parameters
    ----------
    client : dask.distributed.Client or None
    tasks : iterable of Task
        Arguments that are :class:`Shared` are sent once and shared by the tasks
        naming them; arguments that are Tasks (listed earlier) are their results.
    retries : int
        How often a task that raised (not a ClrenderError) is retried, possibly elsewhere.
    progress : bool
        A tqdm bar over the tasks on stderr.
    desc : str
        The bar's label.

    Yields
    ------
    (Task, dict)
        In completion order.  The dict is the task's result, or an error record
        (``"error"`` key) for bad input, for a task that kept raising, or for one
        whose workers kept dying (``"internal": True`` for the last two).

    Examples
    --------
    >>> tasks = [Task(f"sq{i}", square, (i,)) for i in range(4)]  # doctest: +SKIP
    >>> with open_client(workers=2) as client:  # doctest: +SKIP
    ...     results = {t.key: r for t, r in run_tasks(client, tasks)}
    """
    tasks = list(tasks)
    users = _check_order(tasks)
    with _progress(len(tasks), desc, progress) as bar:
        run = _run_inline(tasks, users) if client is None else _run_on_cluster(client, tasks, retries)
        failed = 0
        for task, result in run:
            failed += "error" in result
            bar.update(1)
            if failed:
                bar.set_postfix(failed=failed, refresh=False)
            yield task, result


def _needs(task: Task) -> tuple:
    return tuple(i for i, a in enumerate(task.args) if isinstance(a, Task))


def _run_inline(tasks: list[Task], users: Counter) -> Iterator[tuple[Task, dict]]:
    results = {}  # id(Task) -> its result, while a later task still needs it
    for task in tasks:
        args = [a.value if isinstance(a, Shared) else results[id(a)] if isinstance(a, Task) else a
                for a in task.args]
        try:
            result = _guarded(task.fn, _needs(task), *args)
        except TaskFailed as err:  # a bug: reported in the record, like on the cluster
            result = _internal_error(err, "")
        if users[id(task)]:
            results[id(task)] = result
        for a in task.args:
            if isinstance(a, Task):
                users[id(a)] -= 1
                if not users[id(a)]:
                    del results[id(a)]
        yield task, result


def _run_on_cluster(client, tasks: list[Task], retries: int) -> Iterator[tuple[Task, dict]]:
    dd = _import_dask()
    token = uuid.uuid4().hex[:8]
    futures, pending = {}, {}  # id(Shared or Task) -> future; key -> (future, Task) not yet finished
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*[Ll]arge graph.*")  # a scene travels in its task
        for i, task in enumerate(tasks):
            for a in task.args:
                if isinstance(a, Shared) and id(a) not in futures:
                    futures[id(a)] = client.submit(_value, a.value, key=f"shared-{len(futures)}-{token}",
                                                   pure=False, retries=retries)
            args = [futures[id(a)] if isinstance(a, (Shared, Task)) else a for a in task.args]
            future = client.submit(_guarded, task.fn, _needs(task), *args, key=f"{task.key}-{i}-{token}",
                                   pure=False, retries=retries)
            futures[id(task)] = future
            pending[future.key] = (future, task)
    # The scheduler keeps (and recomputes, should a worker die) what waiting tasks still need.
    futures.clear()
    for future in dd.as_completed([f for f, _ in pending.values()]):
        _, task = pending.pop(future.key)
        try:
            result = future.result()
        except (Exception, asyncio.CancelledError) as err:  # raised after its retries, or KilledWorker
            result = _internal_error(err, _remote_traceback(future))
        yield task, result


def _remote_traceback(future) -> str:
    """The worker's traceback of a failed future, where Dask kept one."""
    try:
        tb = future.traceback()
    except Exception:  # a cancelled future has none
        return ""
    return "".join(traceback.format_tb(tb)) if tb is not None else ""


# ---------------------------------------------------------------- the manifest


class Manifest:
    """``OUTDIR/manifest.json``: one entry per output (finished or failed), rewritten atomically.

    Parameters
    ----------
    path : Path
    resume : bool
        Keep the entries of an existing manifest (else start empty).
    command : str
        Recorded in the file, with clrender's version.
    """

    def __init__(self, path: Path, resume: bool, command: str = "render-many"):
        self.path, self.items = Path(path), {}
        self.header = {"command": command, "clrender": __version__}
        self._saved_at, self._dirty = 0.0, False
        if resume and self.path.exists():
            self.items = _read_manifest(self.path)

    def finished(self, name: str, fingerprint: str, verify: Optional[Callable[[Path], bool]] = None) -> bool:
        """Whether ``name`` was finished with the same settings, and its ``output`` file, if it
        names one, is still there (and passes ``verify``: it loads, with the right shape)."""
        entry = self.items.get(name, {})
        output = entry.get("output")
        if entry.get("status") != "done" or entry.get("fingerprint") != fingerprint:
            return False
        if output is None:
            return True
        path = self.path.parent / output
        return path.is_file() and (verify is None or verify(path))

    def record(self, name: str, entry: dict) -> None:
        self.items[name] = entry
        self._dirty = True
        self.save(force=False)

    def save(self, force: bool = True) -> None:
        """Write the file (if anything changed; at most every 0.5 s unless ``force``)."""
        if not self._dirty or (not force and time.monotonic() - self._saved_at < _SAVE_INTERVAL_S):
            return
        tmp = self.path.with_name(f".{self.path.name}.part")
        tmp.write_text(json.dumps({**self.header, "items": self.items}, indent=1, sort_keys=True))
        os.replace(tmp, self.path)
        self._saved_at, self._dirty = time.monotonic(), False


_ENTRY_FIELDS = {"status": str, "fingerprint": str, "output": (str, type(None))}
"""The manifest entry fields --resume reads, and their types (others are the reader's own notes)."""


def _read_manifest(path: Path) -> dict:
    """The ``items`` of a manifest for --resume, checked field by field (one line naming the fault)."""

    def refuse(why: str):
        return OptionError(f"--resume: {path} is not a clrender manifest ({why}); delete it or run "
                           f"without --resume")

    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise refuse(f"cannot read: {err.strerror or err}") from None
    except UnicodeDecodeError:
        raise refuse("not UTF-8 text") from None
    except RecursionError:
        raise refuse("nested too deeply") from None
    except ValueError as err:
        raise refuse(str(err)) from None
    if not isinstance(data, dict) or not isinstance(data.get("items"), dict):
        raise refuse("expected an object with an 'items' object")
    for name, entry in data["items"].items():
        if not isinstance(entry, dict):
            raise refuse(f"item {name[:60]!r} is not an object")
        for key, kind in _ENTRY_FIELDS.items():
            if key in entry and not isinstance(entry[key], kind):
                raise refuse(f"item {name[:60]!r}: {key} has the wrong type")
        if entry.get("output") is not None and Path(entry["output"]).name != entry["output"]:
            raise refuse(f"item {name[:60]!r}: output {entry['output'][:60]!r} is not a file name")
    return dict(data["items"])


def output_is_whole(path: Path, width: int, height: int) -> bool:
    """Whether an output file loads completely as a height x width RGB image (finite, for .npy).

    --resume re-renders an output that fails: a truncated or emptied file, or another image's."""
    try:
        if path.suffix.lower() == ".npy":
            rgb = np.load(path, allow_pickle=False)
            return (rgb.shape == (height, width, 3) and rgb.dtype == np.float32
                    and bool(np.isfinite(rgb).all()))
        from PIL import Image

        with Image.open(path) as image:
            image.load()  # decodes every row: a truncated file raises here
            return image.size == (width, height) and image.mode == "RGB"
    except (OSError, ValueError, EOFError, SyntaxError):  # PIL and numpy's ways of saying "not whole"
        return False


# ---------------------------------------------------------------- images: jobs, tiles, render task


@dataclass
class Job:
    """One output image: its file name in OUTDIR, where it came from, and what to render.

    ``scene`` is shared by the frames of a camera path (each has its own
    ``camera``); ``error`` is set instead when the scene could not be loaded.
    """

    name: str
    source: str
    scene: Any = None
    camera: Any = None
    fingerprint: str = ""
    error: Optional[str] = None


def _mesh_digest(scene) -> str:
    h = hashlib.sha256()
    for obj in scene.objects:
        for a in (obj.mesh.vertices, obj.mesh.faces, obj.mesh.normals):
            h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def fingerprint(scene, camera=None, mesh_digest: Optional[str] = None) -> str:
    """A digest of everything that decides an image: meshes, materials, lights, camera, size, shading.

    ``--resume`` re-renders an output whose fingerprint changed (an edited scene, other flags).
    """
    settings = {
        "camera": asdict(camera or scene.camera), "lights": [asdict(l) for l in scene.lights],
        "ambient": scene.ambient, "render": asdict(scene.render), "shading": asdict(scene.shading),
        "materials": [asdict(o.material) for o in scene.objects],
        "meshes": mesh_digest or _mesh_digest(scene),
    }
    return hashlib.sha256(json.dumps(settings, sort_keys=True, default=list).encode()).hexdigest()[:24]


def tile_regions(width: int, height: int, tile: int) -> list:
    """The (col0, row0, w, h) tiles of a width x height image, row by row; [None] if it fits one tile."""
    if tile <= 0 or (width <= tile and height <= tile):
        return [None]
    return [(c, r, min(tile, width - c), min(tile, height - r))
            for r in range(0, height, tile) for c in range(0, width, tile)]


def render_part(scene, camera, region, device) -> dict:
    """The worker's task: render ``scene`` (seen from ``camera`` if given), all of it or ``region``.

    Runs on the worker's own device: :func:`clrender.render.get_renderer` in the
    worker process keeps its programs and prepared meshes between tasks.

    Returns
    -------
    dict
        ``rgb`` (h, w, 3) float32, ``region``, ``mode``, ``samples``, ``device``,
        ``worker`` (host:pid) and ``total_ms``.
    """

    if camera is not None:
        scene = replace(scene, camera=camera)
    result = get_renderer(device).render(scene, region=region)
    return {"rgb": result.rgb, "region": region, "mode": result.mode, "samples": result.samples,
            "device": result.device, "worker": f"{socket.gethostname()}:{os.getpid()}",
            "total_ms": result.timings["total_ms"]}


@dataclass
class _Image:
    """An output being assembled from its parts (one, or its tiles)."""

    job: Job
    parts: int
    canvas: Optional[np.ndarray] = None
    workers: set = field(default_factory=set)
    devices: set = field(default_factory=set)
    render_ms: float = 0.0

    def add(self, part: dict) -> bool:
        """Place one part; True when the image is complete."""
        region = part["region"]
        if region is None:
            self.canvas = part["rgb"]
        else:
            if self.canvas is None:
                size = self.job.scene.render
                self.canvas = np.empty((size.height, size.width, 3), np.float32)
            c0, r0, w, h = region
            self.canvas[r0:r0 + h, c0:c0 + w] = part["rgb"]
        self.workers.add(part["worker"])
        self.devices.add(part["device"])
        self.render_ms += part["total_ms"]
        self.parts -= 1
        return self.parts == 0

    def entry(self, mode: str, samples: int) -> dict:
        size = self.job.scene.render
        return {"status": "done", "output": self.job.name, "source": self.job.source,
                "fingerprint": self.job.fingerprint,
                "mode": mode, "samples": samples, "size": [size.width, size.height],
                "workers": sorted(self.workers), "devices": sorted(self.devices),
                "render_ms": round(self.render_ms, 3)}


def _say_error(source: str, message: str) -> None:
    """One line per failed output, naming its scene unless the message already does."""
    from tqdm import tqdm

    scene_file = source.split(" frame ")[0]  # a camera path's frames are "path frame N"
    line = message if scene_file in message else f"{source}: {message}"
    tqdm.write(f"clrender: error: {line}", file=sys.stderr)


def render_many(jobs: list[Job], outdir, client=None, *, tile: int = DEFAULT_TILE, resume: bool = False,
                device=None, task: Callable[..., dict] = render_part, progress: bool = True) -> dict:
    """Render ``jobs`` into ``outdir`` on the cluster (inline if ``client`` is None).

    Each finished image is written at once (atomically) and recorded in
    ``outdir/manifest.json``; a failed one is reported once on stderr and
    recorded with its error, and the others go on.

    Parameters
    ----------
    jobs : list of Job
        From :func:`scene_jobs` or :func:`camera_path_jobs`.
    outdir : str or Path
        Created if missing (its parent must exist).
    client : dask.distributed.Client or None
    tile : int
        On a cluster, images larger than ``tile`` x ``tile`` pixels are split into
        tiles of that size (0: never).  Inline, images are rendered whole.
    resume : bool
        Skip the jobs the manifest records as finished with the same fingerprint.
    device : int or str, optional
        The device spec each worker resolves (None: the worker's default).
    task : callable
        The render task, ``task(scene, camera, region, device) -> dict`` as :func:`render_part`.
    progress : bool

    Returns
    -------
    dict
        ``done``, ``skipped``, ``failed`` (lists of output names) and ``internal``
        (True if a failure was not a user error).
    """
    outdir = Path(outdir)
    _make_folder(outdir)
    manifest = Manifest(outdir / MANIFEST, resume)
    summary = {"done": [], "skipped": [], "failed": [], "internal": False}
    images, tasks = _plan(jobs, manifest, summary, tile if client is not None else 0, resume, device, task)
    try:
        for t, result in run_tasks(client, tasks, progress=progress, desc="render-many"):
            image = images.get(t.meta)
            if image is not None and _place(image, result, outdir, manifest, summary):
                del images[t.meta]  # finished or failed: its other tiles' results are ignored
    finally:
        manifest.save(force=True)
    return summary


def _plan(jobs, manifest, summary, tile, resume, device, task):
    """The images to assemble and the tasks that render them (failed loads and finished jobs left out)."""
    images, tasks, shared = {}, [], {}
    for job in jobs:
        if job.error is not None:
            _failed(job, {"error": job.error}, manifest, summary)
            continue
        size = job.scene.render
        if resume and manifest.finished(job.name, job.fingerprint,
                                        lambda p: output_is_whole(p, size.width, size.height)):
            summary["skipped"].append(job.name)
            continue
        regions = tile_regions(size.width, size.height, tile)
        scene = shared.setdefault(id(job.scene), Shared(job.scene))  # the frames of a path share theirs
        for k, region in enumerate(regions):
            key = job.name if region is None else f"{job.name}-tile{k}"
            tasks.append(Task(key, task, (scene, job.camera, region, device), meta=job.name))
        images[job.name] = _Image(job, len(regions))
    return images, tasks


def _place(image: _Image, result: dict, outdir: Path, manifest: Manifest, summary: dict) -> bool:
    """Take one task's result; write the image once complete. True when the image is done with."""

    if "error" in result:
        _failed(image.job, result, manifest, summary)
        return True
    if not image.add(result):
        return False
    write_image(outdir / image.job.name, image.canvas)
    manifest.record(image.job.name, image.entry(result["mode"], result["samples"]))
    summary["done"].append(image.job.name)
    return True


def _failed(job: Job, record: dict, manifest: Manifest, summary: dict) -> None:
    """Report a failed output once, and record it."""
    _say_error(job.source, record["error"])
    manifest.record(job.name, {"status": "error", "source": job.source,
                               **{k: v for k, v in record.items() if k != "internal"}})
    summary["failed"].append(job.name)
    summary["internal"] |= bool(record.get("internal"))


# ---------------------------------------------------------------- jobs from the command line


def _load(path, args):
    """A scene file with the command's --size and shading flags applied, as `clrender render` loads it."""

    return load_scene_with_overrides(argparse.Namespace(**{**vars(args), "scene": str(path)}))


def _check_flags(args) -> None:
    """Flags wrong for every scene are the command's one error, not a failed image per scene."""

    # a base that takes any sample count, so only what the flags themselves say is checked
    check_options(ShadingOptions(mode="supersample", pattern="r2").with_(**shading_overrides(args)))
    size = parse_size(getattr(args, "size", None))
    if size:
        check_size(*size)


def _check_names(paths, fmt: str) -> None:
    """Two scenes with the same file name would write the same output: refuse before rendering."""
    seen = {}
    for p in paths:
        name = f"{Path(p).stem}.{fmt}"
        if name in seen:
            raise OptionError(f"{seen[name]} and {p} would both write {name}; "
                              f"rename one or render them into different folders")
        seen[name] = p


def scene_jobs(paths, args, fmt: str = "png") -> list[Job]:
    """One job per scene file, named after it (``sphere.toml`` -> ``sphere.png``).

    A scene that fails to load becomes a job carrying its error (it fails alone).
    ``args`` holds the shading flags of :func:`clrender.cli.args.add_shading_arguments`.
    """
    _check_names(paths, fmt)
    jobs = []
    for p in paths:
        name = f"{Path(p).stem}.{fmt}"
        try:
            scene = _load(p, args)
        except ClrenderError as err:
            jobs.append(Job(name, str(p), error=str(err)))
            continue
        jobs.append(Job(name, str(p), scene, fingerprint=fingerprint(scene)))
    return jobs


def camera_path_jobs(path, args, fmt: str = "png") -> list[Job]:
    """One job per frame of a camera path file (``orbit.toml`` -> ``orbit_0000.png`` ...).

    Its scene is loaded once and shared by every frame; a bad path or scene is
    an error of the whole command (raised).
    """

    cp = load_camera_path(path)
    scene = _load(cp.scene, args)
    cameras = cp.cameras(scene.camera)
    digest = _mesh_digest(scene)
    digits = max(4, len(str(len(cameras) - 1)))
    stem = Path(path).stem
    return [Job(f"{stem}_{f:0{digits}d}.{fmt}", f"{path} frame {f}", scene, camera,
                fingerprint(scene, camera, digest)) for f, camera in enumerate(cameras)]


def _output_folder(text: str) -> Path:
    """The output folder, created if missing (its parent must exist); any OS error as one line."""
    if "\0" in text:
        raise OptionError(f"-o {text!r}: the path contains a NUL byte")
    out = Path(text)
    try:
        if out.exists() and not out.is_dir():
            raise OptionError(f"-o {text}: exists and is not a folder")
        if not out.exists() and not out.parent.is_dir():
            raise OptionError(f"-o {text}: folder {out.parent} does not exist")
    except OSError as err:  # a symlink loop, a name too long
        raise OptionError(f"-o {text}: {err.strerror or err}") from None
    return out


def _make_folder(out: Path) -> None:
    try:
        out.mkdir(exist_ok=True)
    except OSError as err:
        raise OptionError(f"-o {out}: cannot create the folder: {err.strerror or err}") from None


def configure_render_many(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenes", nargs="*", metavar="SCENE", help="scene files (.toml)")
    p.add_argument("--camera-path", default=None, metavar="FILE",
                   help="a camera path (.toml or .json): one scene, a frame per camera")
    p.add_argument("-o", "--out", required=True, metavar="OUTDIR",
                   help="output folder (created): one image per scene or frame, and manifest.json")
    p.add_argument("--format", choices=("png", "npy"), default="png",
                   help="output format (.npy: float32 linear HxWx3)")
    p.add_argument("--tile", type=int, default=DEFAULT_TILE, metavar="PX",
                   help=f"on a cluster, split larger images into PX x PX tiles (default {DEFAULT_TILE}; 0: never)")
    add_cluster_arguments(p)
    add_shading_arguments(p)
    add_device_arguments(p)


def run_render_many(args) -> int:
    if bool(args.scenes) == bool(args.camera_path):
        raise OptionError("give scene files or --camera-path FILE (one of the two)")
    if args.tile < 0:
        raise OptionError(f"--tile {args.tile}: expected a tile size in pixels, or 0 for no tiling")
    check_workers(args.workers, args.force)
    outdir = _output_folder(args.out)
    _check_flags(args)
    if args.resume and (outdir / MANIFEST).is_file():  # a bad manifest before any scene is loaded
        _read_manifest(outdir / MANIFEST)
    if args.camera_path:  # a bad input file is named whatever the device
        jobs = camera_path_jobs(args.camera_path, args, args.format)
    else:
        jobs = scene_jobs(args.scenes, args, args.format)
    if args.scheduler is None:  # the device is this machine's: checked once, not once per scene
        select_device_index(args.device)
    with cluster_from_args(args) as client:
        summary = render_many(jobs, outdir, client, tile=args.tile, resume=args.resume, device=args.device)
    done, skipped, failed = (len(summary[k]) for k in ("done", "skipped", "failed"))
    print(f"render-many: {done} rendered, {skipped} already finished, {failed} failed -> "
          f"{outdir / MANIFEST}")
    if failed:
        return 1 if summary["internal"] else 2
    return 0
