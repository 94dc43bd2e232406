"""The command line's parser, built from the table of commands
(dolfinx_halo.cli.commands). Scenes are imported only when one is run (or
listed), not to build the parser."""

from typing import Any

from .. import scenes
from ..compat import DOLFINX_VERSION
from ..version import __version__
from .commands import COMMANDS, SCENE_FORMAT, Command, scene_command
from .options import Parser


def build_parser(argv=None) -> Parser:
    """The parser of every command; a command that is not a scene (and no --help)
    builds no scene parsers (15 ms)."""
    parser = Parser(prog="python -m dolfinx_halo",
                    description="F-actin halos in droplets: a compressible, viscoelastic, assembling and "
                                "disassembling network (FEniCSx). PETSc options go after '--'.")
    parser.add_argument("--version", action="version",
                        version=f"dolfinx_halo {__version__} (dolfinx {DOLFINX_VERSION})")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    wanted = set(argv or ())
    table = list(COMMANDS)
    if not (argv and argv[0] in {c.name for c in COMMANDS} and not wanted & {"-h", "--help"}):
        table += [scene_command(name, describe=name in wanted) for name in scenes.names()]
    for command in table:
        extra: dict[str, Any] = {"formatter_class": SCENE_FORMAT} if command.folder == "scene" else {}
        command.arguments(sub.add_parser(command.name, help=command.help, description=command.description, **extra))
    return parser


def command_of(name) -> Command:
    """The Command called ``name`` (a scene's, if it is one)."""
    return next((c for c in COMMANDS if c.name == name), None) or scene_command(name)  # type: ignore[arg-type]
