"""Subcommands of the ``bimanual`` CLI, one module each.

Every module here defines ``register(subparsers)``, which adds its parser and sets
``func`` (taking the parsed namespace, returning an exit status) as a default. The CLI
discovers them, so a new command is one new module.
"""
