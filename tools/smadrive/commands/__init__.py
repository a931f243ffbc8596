"""Registry of `smadrive` subcommands: one module per command, each exposing `command`."""

from __future__ import annotations

import importlib

import click

#: Modules of smadrive.commands that define a subcommand. To add one (flash, run, simulate,
#: plot, sweep, ...), write smadrive/commands/<name>.py with a click command named `command`
#: and add "<name>" here; cli.py needs no change.
COMMAND_MODULES = ["check", "compile", "show"]
COMMAND_MODULES += [
    "flash",
    "run",
    "stop",
    "clear",
    "record",
    "info",
    "plot",
    "simulate",
    "sweep",
    "demo",
    "board",
]


def load_commands() -> list[click.Command]:
    return [importlib.import_module(f"{__name__}.{m}").command for m in COMMAND_MODULES]
