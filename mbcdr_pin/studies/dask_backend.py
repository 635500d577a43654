"""The patient sweep on a Dask cluster (``mbcdr sweep --scheduler ADDRESS|local``).

:func:`dask_executor` opens a :class:`distributed.Client` on an existing scheduler (its
address, ``tcp://host:8786``) or on a :class:`distributed.LocalCluster` of this machine
(``"local"``: one single-threaded worker process per job), checks that every worker runs
the same mbcdr-pin, and yields the client's :class:`concurrent.futures.Executor`, which
:func:`~mbcdr_pin.studies.patient_sweep.sweep` uses as it uses the default process pool.
The rows do not depend on where they are computed (``tests/test_sweep_backends.py``).

Dask is optional (``pip install "mbcdr-pin[dask]"``); without it ``--scheduler`` is
refused with that command. The workers of a remote cluster need mbcdr-pin installed,
and the files a sweep reads (``--cables``) at the same path (a shared file system);
``mbcdr sweep --help`` and the README say how to start one, with dask-jobqueue on SLURM.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from concurrent.futures import Executor
from contextlib import contextmanager
from typing import Any

from ..exceptions import RefusedError

__all__ = ["INSTALL", "dask_executor", "import_distributed", "worker_versions"]

INSTALL = 'pip install "mbcdr-pin[dask]"'
#: Seconds to wait for a scheduler to answer.
CONNECT_TIMEOUT = 10


def import_distributed() -> Any:
    """``distributed``, or a refusal naming the command that installs it."""
    try:
        import distributed
    except ImportError as exc:
        raise RefusedError(f"--scheduler needs Dask's distributed scheduler: {INSTALL}") \
            from exc
    return distributed


def worker_versions() -> dict[str, str]:
    """The versions that decide a row, where this runs (on each worker)."""
    import numpy
    import pinocchio

    import mbcdr_pin
    from mbcdr_pin.sim import plant_kernel

    # the plant's kernel too: the two agree to rounding, which a controller can amplify
    return {"mbcdr-pin": mbcdr_pin.__version__, "pinocchio": pinocchio.__version__,
            "numpy": numpy.__version__,
            "plant kernel": "numba" if plant_kernel.compiled() else "reference"}


@contextmanager
def dask_executor(scheduler: str, workers: int | None = None) -> Iterator[Executor]:
    """An executor on a Dask cluster; the client (and a local cluster) closed on exit.

    Args:
        scheduler: ``"local"``, or the address of a running scheduler.
        workers: the worker processes of a local cluster (default: the CPUs available).

    Raises:
        RefusedError: Dask is missing, the scheduler does not answer, or a worker lacks
            mbcdr-pin or runs another version of it.
    """
    distributed = import_distributed()
    cluster = None
    if scheduler == "local":
        cluster = distributed.LocalCluster(
            n_workers=workers or _cpus(), threads_per_worker=1, processes=True,
            # its HTTP server on a free loopback port (None would still try 8787)
            dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
        client = distributed.Client(cluster)
    else:
        try:
            client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as exc:
            raise RefusedError(f"cannot reach the Dask scheduler at {scheduler}: "
                               f"{' '.join(str(exc).split())[:160]}") from exc
    try:
        _check_workers(client)
        yield client.get_executor(pure=False)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _cpus() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


def _check_workers(client: Any) -> None:
    """Every worker must compute rows as this process does."""
    here = worker_versions()
    try:
        there = client.run(worker_versions)
    except Exception as exc:  # noqa: BLE001 - e.g. ModuleNotFoundError on a worker
        raise RefusedError(f"the Dask workers cannot run mbcdr-pin ({type(exc).__name__}: "
                           f"{str(exc)[:120]}): install mbcdr-pin {here['mbcdr-pin']} on "
                           "every worker") from exc
    for address, versions in there.items():
        if versions != here:
            raise RefusedError(f"the Dask worker {address} runs {versions}, this process "
                               f"{here}: the rows would not be comparable")
