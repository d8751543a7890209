"""The package's build backend: maturin's, with two differences.

- The wheel brings the `mavswarm` binary as well as the extension module
  (`mavswarm._world`, which maturin builds from crates/mavswarm-py): before
  maturin builds a wheel, this backend builds the binary with cargo (the
  repository's Cargo.toml, `--release`, the same target directory) and
  copies it into `_build/data/scripts/`, which maturin ships as wheel data
  (`tool.maturin.data`): pip installs it into the environment's scripts
  folder, where `mavswarm.binary` finds it.
- Without cargo on PATH maturin's backend would quietly download a Rust
  toolchain (about 1 GB) into a temporary folder and build there for
  minutes. This backend stops at once instead, with a message that says
  what is missing and what to do.

Every hook delegates to maturin once cargo is found."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path
from typing import Any, Mapping, Optional

# Never let maturin bootstrap a toolchain behind the user's back.
os.environ["MATURIN_NO_INSTALL_RUST"] = "1"

import maturin  # noqa: E402  (after the environment variable)

NO_CARGO = (
    "mavswarm: installing from source needs Rust: no `cargo` on PATH.\n"
    "The build compiles the mavswarm binary with cargo (a cold build takes 6 to 15 minutes on 2 cores).\n"
    "Install Rust from https://rustup.rs (then open a new shell so that cargo is on PATH) and run pip again,\n"
    "or install a wheel built on a machine with Rust (`pip wheel ./python -w dist/`): a wheel needs no Rust."
)


class MissingCargo(RuntimeError):
    """Raised by every build hook when cargo is not on PATH."""


def _need_cargo() -> None:
    if shutil.which("cargo") is None:
        raise MissingCargo(NO_CARGO)
    # maturin wants the data folder to exist from the metadata step on.
    (Path(__file__).resolve().parent / "data" / "scripts").mkdir(parents=True, exist_ok=True)


Config = Optional[Mapping[str, Any]]

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
EXE = "mavswarm.exe" if os.name == "nt" else "mavswarm"


def _stage_binary() -> None:
    """`cargo build --release` of the binary, copied into the wheel data."""
    # The whole workspace, as the test command builds it: the same features
    # (resolver 1), so that maturin then finds every crate built.
    subprocess.run(["cargo", "build", "--release", "--workspace", "--manifest-path", str(REPO / "Cargo.toml")],
                   check=True)
    target = Path(os.environ.get("CARGO_TARGET_DIR") or REPO / "target")
    scripts = HERE / "data" / "scripts"
    scripts.mkdir(parents=True, exist_ok=True)
    shutil.copy2(target / "release" / EXE, scripts / EXE)


def get_requires_for_build_wheel(config_settings: Config = None) -> list[str]:
    _need_cargo()
    return maturin.get_requires_for_build_wheel(config_settings)


def get_requires_for_build_sdist(config_settings: Config = None) -> list[str]:
    _need_cargo()
    return maturin.get_requires_for_build_sdist(config_settings)


def get_requires_for_build_editable(config_settings: Config = None) -> list[str]:
    _need_cargo()
    return maturin.get_requires_for_build_wheel(config_settings)


def prepare_metadata_for_build_wheel(metadata_directory: str, config_settings: Config = None) -> str:
    _need_cargo()
    return maturin.prepare_metadata_for_build_wheel(metadata_directory, config_settings)


def prepare_metadata_for_build_editable(metadata_directory: str, config_settings: Config = None) -> str:
    _need_cargo()
    return maturin.prepare_metadata_for_build_wheel(metadata_directory, config_settings)


def build_wheel(wheel_directory: str, config_settings: Config = None, metadata_directory: Optional[str] = None) -> str:
    _need_cargo()
    _stage_binary()
    return maturin.build_wheel(wheel_directory, config_settings, metadata_directory)


def build_editable(wheel_directory: str, config_settings: Config = None,
                   metadata_directory: Optional[str] = None) -> str:
    _need_cargo()
    _stage_binary()
    return maturin.build_editable(wheel_directory, config_settings, metadata_directory)


def build_sdist(sdist_directory: str, config_settings: Config = None) -> str:
    _need_cargo()
    return maturin.build_sdist(sdist_directory, config_settings)
