"""The ``stiffcal`` command line: one module a group of subcommands, each with ``register``."""
