"""Command-line values coerced without pydantic, for a fast start.

typer (0.29) coerces every parameter through a pydantic TypeAdapter, and importing pydantic for that
costs ~0.1 s per run (about half of `vsfs analyze`'s start-up). The values vsfs takes are plain: str,
float, int, Path and lists of them. For those, `FastGroup` gives each parameter a coercion that
handles the plain spellings directly (the same result the adapter gives; tests/cli/test_cli_startup.py
compares them) and hands everything else (odd spellings, bad values) to typer's own coercion, so
results and error messages stay typer's. Parameters of any other kind keep typer's coercion.

It also shows arguments in the help as their metavar (`LOG`), as click does.

This is vsfs's one compat module for typer: the only place that uses typer internals
(`_TyperParameter._runtime_param`, `typer._coercion`, `typer._param_types`,
`TyperArgument._usage_display_name` and `display_type_rich`; typer pinned <0.30). When
they are not there, nothing is changed and typer works as usual, only slower; the contract test in
tests/cli/test_cli_startup.py fails loudly in that case, so a typer upgrade cannot slow vsfs down unseen.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, get_args, get_origin

import typer
from typer.core import TyperGroup

try:
    from typer import _coercion, _param_types

    _coercion.RuntimeParam, _coercion.build_runtime_param, _param_types.coerce_cli_path  # noqa: B018
except (ImportError, AttributeError):  # another typer: keep its own coercion
    _coercion = _param_types = None  # type: ignore[assignment]

# Spellings on which Python and pydantic agree exactly (pydantic also takes "1_0", " 1", "0.0" as an
# int, ...: those go to typer's own coercion)
_FLOAT = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
_INT = re.compile(r"[+-]?\d{1,18}")
_NO = object()  # "not a plain value: ask typer"


def _plain(annotation: Any, value: Any) -> Any:
    """value coerced to annotation if it is a plain spelling, else _NO. Path results are checked
    further by the caller."""
    if not isinstance(value, str):
        return _NO
    if annotation is str:
        return value
    if annotation is float and _FLOAT.fullmatch(value):
        return float(value)
    if annotation is int and _INT.fullmatch(value):
        return int(value)
    if annotation is Path and value and str(Path(value)) == value:  # typer's messages show value
        return Path(value)
    return _NO


if _coercion is not None:

    @dataclass(frozen=True)
    class _FastRuntimeParam(_coercion.RuntimeParam):
        """Plain values directly; the rest through the coercion typer would have used."""

        def _coerce_value(self, value: Any, param: Any, ctx: Any) -> Any:
            origin: Any = get_origin(self.annotation)
            if origin is list:
                items = value if isinstance(value, (list, tuple)) else [value]
                done = [self._one(get_args(self.annotation)[0], item, param, ctx) for item in items]
                if all(d is not _NO for d in done):
                    return done
            else:
                done = self._one(self.annotation, value, param, ctx)
                if done is not _NO:
                    return done
            return _coercion.build_runtime_param(param.type_descriptor)._coerce_value(value, param, ctx)

        def _one(self, annotation: Any, value: Any, param: Any, ctx: Any) -> Any:
            done = _plain(annotation, value)
            if annotation is Path and done is not _NO:
                # typer's path checks (exists, dash, ...) on the Path pydantic would have made
                info = self.parameter_info
                return _param_types.coerce_cli_path(
                    done, info, path_type=info.path_type or Path, param=param, ctx=ctx
                )
            return done


def _fast(param: Any) -> bool:
    """Whether param is a typer parameter of a plain type, with nothing typer must do itself."""
    desc = getattr(param, "type_descriptor", None)
    if _coercion is None or desc is None or getattr(param, "_runtime_param", _NO) is not None:
        return False
    info, annotation = desc.parameter_info, desc.annotation
    if get_origin(annotation) is list:
        (annotation,) = get_args(annotation)
    plain = annotation in (str, float, int, Path, bool)  # bool: typer passes flags' bools on itself,
    # but builds the coercion first (unset flags give None, which never reaches it)
    special = info.parser is not None or desc.is_file or desc.is_choice or desc.is_ranged
    return plain and not special and info.path_type in (None, Path)


def _install_one(param: Any) -> None:
    desc = param.type_descriptor
    param._runtime_param = _FastRuntimeParam(parameter_info=desc.parameter_info, annotation=desc.annotation)


def _plain_argument_help(param: Any) -> None:
    """An argument shown as its metavar, like click's (`LOG`, `DIR...`): typer 0.29 writes `{LOG}` in
    the usage line and a type label (`<path>`, `<list[Path]>`) beside it, neither of which a user types."""
    if getattr(param, "param_type_name", "") != "argument" or not hasattr(param, "_usage_display_name"):
        return
    name = param.metavar or param.name.upper()
    param._usage_display_name = lambda: name if param.required else f"[{name}]"
    param.display_type_rich = lambda ctx: None


def install(command: Any) -> None:
    """Give every plain parameter of command and its subcommands the fast coercion and plain help."""
    for param in command.params:
        if _fast(param):
            _install_one(param)
        _plain_argument_help(param)
    for sub in getattr(command, "commands", {}).values():
        install(sub)


class FastGroup(TyperGroup):
    """The vsfs command group, its parameters coerced without pydantic where they are plain."""

    def __init__(self, **attrs: Any) -> None:
        super().__init__(**attrs)
        install(self)

    def main(
        self,
        args: Any = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        windows_expand_args: bool = True,
        **extra: Any,
    ) -> Any:
        """Usage errors as the documented one line `vsfs: error: ...` and exit 2 (typer: a box).
        typer vendors click as `typer._click`: its exceptions are caught here, nowhere else."""
        import sys

        from typer._click import exceptions as cx

        from vsfs_cli.cli.common import echo_error, usage_error_line

        if not standalone_mode:
            return super().main(args, prog_name, complete_var, False, windows_expand_args, **extra)
        argv = list(sys.argv[1:] if args is None else args)
        try:
            code = super().main(argv, prog_name, complete_var, False, windows_expand_args, **extra)
        except cx.NoArgsIsHelpError as err:
            err.show()  # `vsfs` alone: the help
            sys.exit(0)
        except cx.UsageError as err:
            echo_error(usage_error_line(err, argv))
            sys.exit(2)
        except cx.ClickException as err:
            echo_error(err.format_message())
            sys.exit(err.exit_code)
        except typer.Abort:
            echo_error("aborted")
            sys.exit(1)
        sys.exit(code if isinstance(code, int) else 0)

    # --help is made per command when first needed (it depends on the context), and coerced too
    def parse_args(self, ctx: Any, args: list[str]) -> list[str]:
        _install_help(self, ctx)
        return super().parse_args(ctx, args)

    def resolve_command(self, ctx: Any, args: list[str]) -> Any:
        name, cmd, rest = super().resolve_command(ctx, args)
        if cmd is not None:
            _install_help(cmd, ctx)  # a subcommand's context inherits the help option names
        return name, cmd, rest


def _install_help(command: Any, ctx: Any) -> None:
    help_option = command.get_help_option(ctx)
    if help_option is not None and _fast(help_option):
        _install_one(help_option)
