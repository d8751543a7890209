"""Finding the `mavswarm` binary."""

from __future__ import annotations

import os
import shutil
import sysconfig
from pathlib import Path

EXE = "mavswarm.exe" if os.name == "nt" else "mavswarm"


def installed_binary() -> Path | None:
    """The binary installed with this package's wheel (maturin puts it in
    the environment's scripts folder), or None."""
    folders = [sysconfig.get_path("scripts")]
    # --user installs put scripts elsewhere.
    try:
        folders.append(sysconfig.get_path("scripts", f"{os.name}_user"))
    except KeyError:
        pass
    for folder in folders:
        if folder:
            path = Path(folder) / EXE
            if path.is_file() and os.access(path, os.X_OK):
                return path
    return None


def find_binary(explicit: str | os.PathLike[str] | None = None) -> str:
    """The path of the `mavswarm` binary to run, in this order: `explicit`
    (the pytest option `--mavswarm-bin`), the `MAVSWARM_BIN` environment
    variable, the binary installed with this package, the first `mavswarm`
    on PATH. Raises FileNotFoundError naming what was tried."""
    tried = []
    for source, value in (("--mavswarm-bin", explicit), ("MAVSWARM_BIN", os.environ.get("MAVSWARM_BIN"))):
        if value:
            path = Path(value)
            if path.is_file():
                return str(path)
            tried.append(f"{source}={value} (no such file)")
    path = installed_binary()
    if path is not None:
        return str(path)
    tried.append("the binary installed with the package (none)")
    found = shutil.which(EXE)
    if found:
        return found
    tried.append("PATH (no mavswarm)")
    raise FileNotFoundError("no mavswarm binary: tried " + "; ".join(tried)
                            + ". Build one with `cargo build --release` and set MAVSWARM_BIN, "
                            "or `pip install ./python`.")
