"""Subcommands of this package (none yet)."""

from server.cli import Command

COMMANDS: list[Command] = []
