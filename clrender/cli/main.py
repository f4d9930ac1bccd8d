"""The `clrender` command line.

Each command is a pair of functions in the module of the layer it belongs to:
``configure(parser)`` adds its arguments, ``run(args) -> int`` does the work.  User errors
(:class:`ClrenderError`) print one line and exit with code 2, no traceback.
"""
from __future__ import annotations

import argparse
import sys

from clrender import __version__, distributed
from clrender.bench import command as bench
from clrender.cli import explain, render
from clrender.errors import ClrenderError
from clrender.plotter import compare

try:  # the GUI command needs nothing beyond the core to configure; Qt is imported when it runs
    from clrender.gui import app as gui
except ImportError:  # a partial install without the gui package
    gui = None

COMMANDS = {
    "devices": (render.configure_devices, render.run_devices, "list OpenCL platforms and devices, mark the default"),
    "render": (render.configure_render, render.run_render, "render a scene file to .png or .npy"),
    "explain": (explain.configure, explain.run, "print a scene's effect set and build options"),
    "bench": (bench.configure, bench.run, "accuracy versus time, performance and effect benchmarks"),
    "compare": (compare.configure, compare.run, "VTK Gouraud | VTK Phong | clrender panels in one image"),
    "gui": (gui.configure, gui.run, "the desktop comparison window") if gui else None,
    "render-many": (distributed.configure_render_many, distributed.run_render_many,
                    "render a list of scenes or a camera path (optionally on Dask)"),
}


class _Parser(argparse.ArgumentParser):
    """argparse whose usage errors are one line and exit code 2."""

    def error(self, message):
        self.exit(2, f"clrender: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="clrender", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"clrender {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, entry in COMMANDS.items():
        if entry is None:
            continue
        configure, run, help_text = entry
        p = sub.add_parser(name, help=help_text, description=help_text)
        configure(p)
        p.set_defaults(_run=run)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except ClrenderError as err:
        print(f"clrender: error: {err}", file=sys.stderr)
        return err.exit_code
    except KeyboardInterrupt:
        print("clrender: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
