"""Command-line interface: a thin layer over the public API.

Each module in this package that defines ``register(subparsers)`` adds one
subcommand; its parser's ``func`` attribute runs it and returns the exit code.
Modules import heavy dependencies only inside their run function.
"""
