"""The options every command that runs on Dask shares (--scheduler,
--workers, --upload-library) and the cluster they open, its failures as
one-line errors."""

from __future__ import annotations

import argparse
import contextlib
import re
from collections.abc import Iterator
from typing import TYPE_CHECKING

from .arguments import number
from .errors import EXIT_ENVIRONMENT, CliError

if TYPE_CHECKING:
    from distributed import Client

# HOST is a name, an IPv4 address or a bracketed IPv6 one ([::1])
_HOST = r"(\[[0-9A-Fa-f:.]+\]|[^\s/:\[\]]+)"
_ADDRESS = re.compile(rf"^(tcp|tls|ucx|inproc)://{_HOST}(:\d{{1,5}})?$|^{_HOST}:\d{{1,5}}$")


def scheduler_address(text: str) -> str:
    if not _ADDRESS.match(text):
        raise argparse.ArgumentTypeError(f"{text!r} is not a scheduler address; allowed: tcp://HOST:PORT")
    return text if "://" in text else f"tcp://{text}"


def add_cluster_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scheduler", type=scheduler_address, metavar="tcp://HOST:PORT",
                   help="run on an existing Dask cluster (default: a local cluster, one worker per core)")
    p.add_argument("--workers", type=number(1, 1024, "an integer in [1, 1024]", integer=True), default=None,
                   help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--upload-library", action="store_true",
                   help="send this checkout's build/librins.so to every worker (else each uses its own, "
                        "which must be the same build)")


def check_cluster_options(args: argparse.Namespace) -> None:
    """What the options cannot mean together (before anything is written)."""
    if args.scheduler and args.workers:
        raise CliError("--workers limits the local cluster; with --scheduler the cluster's own workers run",
                       "leave out one of them")


@contextlib.contextmanager
def open_cluster(args: argparse.Namespace) -> Iterator[Client]:
    """batch.cluster.open_client for the options, failures as CliError (exit 3)."""
    from ..batch.cluster import ClusterError, FingerprintMismatch, open_client

    check_cluster_options(args)
    try:
        with open_client(args.scheduler, args.workers, args.upload_library) as client:
            yield client
    except FingerprintMismatch as exc:
        raise CliError(str(exc), "the same commit built on every node (make lib), or --upload-library",
                       EXIT_ENVIRONMENT) from None
    except ClusterError as exc:
        raise CliError(str(exc), "start one with `dask scheduler` and `dask worker`, or check the address",
                       EXIT_ENVIRONMENT) from None
