"""The package's PEP 517 build backend: maturin's, run with rustflags that suit a Python extension.

The repository's root ``.cargo/config.toml`` gives the target ``x86_64-unknown-linux-gnu`` the flags
``+crt-static`` and ``relocation-model=static``, which make the ``agent`` binary fully static. Cargo reads
that file for any build under the repository, and joins the rustflags of nested config files rather than
replacing them, and rustc honours ``+crt-static`` over a later ``-crt-static``, so no config file in
``python/`` can undo it. A set ``RUSTFLAGS`` replaces every config file's rustflags, so this backend sets
it (unless the caller set ``RUSTFLAGS`` or ``CARGO_ENCODED_RUSTFLAGS`` already) before handing over to
maturin: the extension and its dependencies build dynamic and position-independent, as a shared library
loaded by Python must be.
"""

import os

import maturin

#: The rustflags of the extension build.
RUSTFLAGS = "-C target-feature=-crt-static -C relocation-model=pic"


def _set_rustflags():
    """Sets ``RUSTFLAGS`` for the cargo that maturin runs, unless the caller chose rustflags."""
    if "RUSTFLAGS" not in os.environ and "CARGO_ENCODED_RUSTFLAGS" not in os.environ:
        os.environ["RUSTFLAGS"] = RUSTFLAGS


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    """PEP 517 ``build_wheel``: maturin's, with the extension's rustflags."""
    _set_rustflags()
    return maturin.build_wheel(wheel_directory, config_settings, metadata_directory)


def build_editable(wheel_directory, config_settings=None, metadata_directory=None):
    """PEP 660 ``build_editable``: maturin's, with the extension's rustflags."""
    _set_rustflags()
    return maturin.build_editable(wheel_directory, config_settings, metadata_directory)


def build_sdist(sdist_directory, config_settings=None):
    """PEP 517 ``build_sdist``: maturin's."""
    return maturin.build_sdist(sdist_directory, config_settings)


def prepare_metadata_for_build_wheel(metadata_directory, config_settings=None):
    """PEP 517 ``prepare_metadata_for_build_wheel``: maturin's, with the extension's rustflags."""
    _set_rustflags()
    return maturin.prepare_metadata_for_build_wheel(metadata_directory, config_settings)


def get_requires_for_build_wheel(config_settings=None):
    """PEP 517 ``get_requires_for_build_wheel``: maturin's."""
    return maturin.get_requires_for_build_wheel(config_settings)


def get_requires_for_build_editable(config_settings=None):
    """PEP 660 ``get_requires_for_build_editable``: maturin's."""
    return maturin.get_requires_for_build_editable(config_settings)


def get_requires_for_build_sdist(config_settings=None):
    """PEP 517 ``get_requires_for_build_sdist``: maturin's."""
    return maturin.get_requires_for_build_sdist(config_settings)
