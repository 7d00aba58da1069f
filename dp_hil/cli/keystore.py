"""`dp-hil keystore`: a DDS-Security keystore made with openssl (sros2 is not on PyPI)."""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "keystore"
HELP = "a DDS-Security keystore (CA, enclaves /dp_hil and /dp_hil/monitor) made by openssl"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("directory", type=Path, help="new directory for the keystore")


def main(args: argparse.Namespace) -> int:
    from dp_hil.graph.keystore import ENCLAVES, create

    try:
        made = create(args.directory)
    except (RuntimeError, FileExistsError) as exc:
        raise ValueError(str(exc)) from exc
    for enclave, path in zip(ENCLAVES, made, strict=True):
        print(f"enclave {enclave.name}: {path}")
    print(
        "use: dp-hil run SCENARIO --secure "
        + str(args.directory)
        + " (needs a Fast DDS built with security: docs/security.md)"
    )
    return 0
