"""``stiffcal``: calibrate linear DEM contact stiffnesses (Kn, Ks) to a target E and nu."""

from __future__ import annotations

import os

# One BLAS thread unless the user asks for more (set before numpy is imported): threaded BLAS gains
# nothing on the memory-bound vector operations of the linear engine's conjugate gradients and
# fights numba's OpenMP threads for the cores (measured on 2 cores: CG iterations 2-4x slower).
for _var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import importlib  # noqa: E402
import logging  # noqa: E402
import re  # noqa: E402
import sys  # noqa: E402

#: Modules that contribute subcommands; each has ``register(subparsers)``.
COMMAND_MODULES = (
    "calib.cli.homog_cmds",      # derive, predict, invert
    "calib.cli.plugins_cmd",     # plugins
    "calib.cli.sim_cmds",        # pack, test
    "calib.cli.calibrate_cmd",   # calibrate
    "calib.cli.study_cmds",      # study packing-fit
    "calib.cli.export_cmd",      # export
    "calib.cli.scan_cmd",        # scan
)

EPILOG = """examples:
  stiffcal calibrate                       # the built-in default case
  stiffcal derive --dim 2                  # derived vs printed equations
  stiffcal predict --dim 3 --kn 1e8 --ks 5e7 --radius 0.25 --contact-density 24
  stiffcal plugins                         # registered simulators
"""


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr and exit status 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


#: A negative number (exponent allowed) or a comma list starting with one, e.g. a --box: argparse
#: alone takes ``-1e7`` or ``-1.2,3,-4,5`` for an option.
_NEGATIVE = re.compile(r"^-(\d|\.\d)[\d.eE+\-,]*$|^-(inf|nan)$", re.IGNORECASE)


def join_negative_values(argv: list[str]) -> list[str]:
    """``--E -1e7`` -> ``--E=-1e7``, so a negative value in any notation reaches the option."""
    out: list[str] = []
    for tok in argv:
        if out and _NEGATIVE.match(tok) and out[-1].startswith("--") and "=" not in out[-1]:
            out[-1] = f"{out[-1]}={tok}"
        else:
            out.append(tok)
    return out


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(
        prog="stiffcal", description=__doc__, epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    from importlib.metadata import PackageNotFoundError, version

    try:
        ver = version("stiffcal")
    except PackageNotFoundError:
        ver = "source"
    p.add_argument("--version", action="version", version=f"stiffcal {ver}")
    p.add_argument("-v", "--verbose", action="count", default=0, help="log more (-vv for debug)")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    for mod in COMMAND_MODULES:
        try:
            m = importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name == mod:
                continue
            raise
        m.register(sub)
    return p


def user_errors() -> tuple[type[BaseException], ...]:
    """Exception types that mean 'bad input': one line on stderr, exit 2."""
    from homog.errors import HomogError
    from simulators.errors import OutputError, SetupError

    from ..errors import CalibError, UsageError

    return (HomogError, SetupError, CalibError, UsageError, OutputError, FileNotFoundError, IsADirectoryError,
            PermissionError)


def _terminate(signum, frame):
    """SIGTERM ends a command the way Ctrl-C does, so a run stops between whole writes."""
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    import signal

    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _terminate)
    command = "start-up"
    try:  # an interrupt while the modules load or the arguments parse is an interrupt too
        parser = build_parser()
        args = parser.parse_args(join_negative_values(sys.argv[1:] if argv is None else list(argv)))
        command = args.command or command
        _configure_output(args.verbose)
        if not getattr(args, "func", None):
            parser.print_help()
            return 0
        from simulators.errors import RunError

        try:
            return int(args.func(args) or 0)
        except user_errors() as exc:
            print(f"stiffcal {command}: error: {exc}", file=sys.stderr)
            return 2
        except RunError as exc:
            print(f"stiffcal {command}: run failed: {exc}", file=sys.stderr)
            return 1
        except OSError as exc:  # a file the operating system refused, read or written, named with why
            from simulators.atomic import os_reason

            where = f"cannot use {exc.filename!r}: " if getattr(exc, "filename", None) else ""
            print(f"stiffcal {command}: error: {where}{os_reason(exc)}", file=sys.stderr)
            return 2
    except KeyboardInterrupt:
        print(f"stiffcal {command}: interrupted", file=sys.stderr)
        return 130


def _configure_output(verbose: int) -> None:
    """Log to stderr at the level of ``-v``; numpy's floating-point RuntimeWarnings only with ``-v``
    (the commands check their results and say what went wrong in one line)."""
    import warnings

    logging.basicConfig(level=(logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)],
                        format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    if verbose:
        logging.captureWarnings(True)
    else:
        warnings.filterwarnings("ignore", category=RuntimeWarning)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
