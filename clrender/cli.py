"""The `clrender` command line.

Every subcommand lives in the module of its stage and is registered in
COMMANDS as "module:configure,run": ``configure(parser)`` adds its
arguments, ``run(args) -> int`` does the work.  User errors
(:class:`ClrenderError`) print one line and exit with code 2, no traceback.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from .errors import ClrenderError

COMMANDS = {
    "devices": ("clrender.cli_render", "configure_devices", "run_devices",
                "list OpenCL platforms and devices, mark the default"),
    "render": ("clrender.cli_render", "configure_render", "run_render",
               "render a scene file to .png or .npy"),
    "explain": ("clrender.effects", "configure_explain", "run_explain",
                "print a scene's effect set and build options"),
    "bench": ("clrender.bench", "configure", "run", "accuracy versus time benchmark"),
    "compare": ("clrender.compare", "configure", "run", "VTK Gouraud | VTK Phong | clrender panels in one image"),
    "gui": ("clrender.gui.app", "configure", "run", "the desktop comparison window"),
    "render-many": ("clrender.distributed", "configure_render_many", "run_render_many",
                    "render a list of scenes or a camera path (optionally on Dask)"),
}


class _Parser(argparse.ArgumentParser):
    """argparse whose usage errors are one line and exit code 2."""

    def error(self, message):
        self.exit(2, f"clrender: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="clrender", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, (module, configure, run, help_text) in COMMANDS.items():
        try:
            mod = importlib.import_module(module)
        except ImportError:
            continue  # an optional part (e.g. the GUI without its extras) is simply absent
        p = sub.add_parser(name, help=help_text, description=help_text)
        getattr(mod, configure)(p)
        p.set_defaults(_run=getattr(mod, run))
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
