"""The ``camsmooth`` command: a thin argparse layer over the camsmooth library.

Installed as ``camsmooth.cli`` (never a bare ``cli`` module). Each subcommand lives in its own
``cmd_*.py`` with a ``register(subparsers)`` function; it parses, calls the public API, prints.
"""
