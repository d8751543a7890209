"""The package's build backend: maturin's, with one difference. Building
from source compiles the `mavswarm` binary with cargo; without cargo on
PATH maturin's backend would quietly download a Rust toolchain (about
1 GB) into a temporary folder and build there for minutes. This backend
stops at once instead, with a message that says what is missing and what
to do. Every hook delegates to maturin once cargo is found."""

from __future__ import annotations

import os
import shutil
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


Config = Optional[Mapping[str, Any]]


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
    return maturin.build_wheel(wheel_directory, config_settings, metadata_directory)


def build_editable(wheel_directory: str, config_settings: Config = None,
                   metadata_directory: Optional[str] = None) -> str:
    _need_cargo()
    return maturin.build_editable(wheel_directory, config_settings, metadata_directory)


def build_sdist(sdist_directory: str, config_settings: Config = None) -> str:
    _need_cargo()
    return maturin.build_sdist(sdist_directory, config_settings)
