"""The analysis options as flags, made from the one table (config/options.py `OPTIONS`): `vsfs analyze`,
`vsfs batch` and `vsfs check` get every one, with the same name, metavar, default and help; `vsfs info`
and `vsfs view` the ones they use. A command declares `options: Options` as a parameter; the flags
take its place in the signature typer reads, and the command gets them as one validated `Options`
(its own `--out`, `--format`, ... laid on with `dataclasses.replace`).
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Annotated, Any, Optional, TypeVar, get_type_hints

import typer

from vsfs_cli.cli.common import handled
from vsfs_cli.config.options import OPTIONS, Option, Options

F = TypeVar("F", bound=Callable[..., Any])


def _flag(option: Option) -> inspect.Parameter:
    # every value is taken as text and checked by the table's rule (`--mass 114kg` and
    # `vsfs_cli.analyze(..., mass="114kg")` fail with the same message); a path as a path
    kind: Any = Optional[Path] if option.kind == "file" else Optional[str]  # noqa: UP045
    info = typer.Option(option.flag_name, metavar=option.metavar, help=option.help)
    return inspect.Parameter(option.name, inspect.Parameter.KEYWORD_ONLY, default=None,
                             annotation=Annotated[kind, info])  # fmt: skip


def analysis_options(only: Iterable[str] | None = None) -> Callable[[F], F]:
    """Give the command the flags of the table's options (`only`: these, by name) in place of its
    `options: Options` parameter."""
    wanted = [o for o in OPTIONS if o.flag and (only is None or o.name in set(only))]

    def decorate(command: F) -> F:
        hints = get_type_hints(command, include_extras=True)
        own = [p.replace(annotation=hints.get(p.name, p.annotation))
               for p in inspect.signature(command).parameters.values()]  # fmt: skip
        at = next(i for i, p in enumerate(own) if p.name == "options")
        rest = [p.replace(kind=inspect.Parameter.KEYWORD_ONLY) for p in own[at + 1 :]]
        params = [*own[:at], *(_flag(o) for o in wanted), *rest]

        @functools.wraps(command)
        def wrapper(**kwargs: Any) -> Any:
            given = {o.name: kwargs.pop(o.name) for o in wanted}
            with handled(kwargs["ctx"], bool(kwargs.get("debug"))):
                options = Options(**given)
            return command(**kwargs, options=options)

        del wrapper.__wrapped__  # typer reads the signature below, not the command's
        wrapper.__signature__ = inspect.Signature(params)  # type: ignore[attr-defined]
        wrapper.__annotations__ = {p.name: p.annotation for p in params}
        return wrapper  # type: ignore[return-value]

    return decorate
