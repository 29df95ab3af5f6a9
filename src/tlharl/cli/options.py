"""Argument helpers shared by the sub-commands."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

from tlharl.errors import ConfigError


def parse_option(text: str) -> tuple[str, Any]:
    """``KEY=VALUE``, VALUE read as JSON when it parses (numbers, booleans, lists), else text."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value


def output_path(path: str, suffixes: tuple[str, ...]) -> Path:
    """Check an output path before any work: accepted suffix, existing writable folder."""
    target = Path(path)
    if target.suffix.lower() not in suffixes:
        raise ConfigError(f"output file {path} must end with {' or '.join(suffixes)}")
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise ConfigError(f"cannot write {path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise ConfigError(f"cannot write {path}: folder {folder} is not writable")
    if target.is_dir():
        raise ConfigError(f"cannot write {path}: it is a folder")
    return target
