"""Load YAML configuration files into pydantic models, with errors that name file, line, column and field.

YAML is read with a ``yaml.SafeLoader`` subclass only: no Python tags, no evaluated expressions.
Every problem becomes a :class:`ConfigError` whose text is ``path:line:column: field: message``.
Problems that belong to no one field name a pseudo-field: ``<syntax>`` (the YAML does not
parse), ``<text>`` (a character or encoding problem), ``<document>`` (the file as a whole).
Checks that involve several fields (in a model validator, or while building a scenario) raise
:class:`FieldError` naming the field they are about, so they are reported at its line too.
"""

from __future__ import annotations

import collections.abc
import dataclasses
import datetime
import difflib
import types
import typing
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar, get_args, get_origin

import pydantic
import yaml

__all__ = ["ConfigError", "ConfigModel", "FieldError", "Marks", "load_model", "load_yaml", "locate", "validate"]

M = TypeVar("M", bound=pydantic.BaseModel)
Pos = tuple[int, int]  # 1-based (line, column)

_MERGE_TAG = "tag:yaml.org,2002:merge"
DOCUMENT, SYNTAX, TEXT = "<document>", "<syntax>", "<text>"  # pseudo-fields (module docstring)
_KINDS = {"int": "an integer", "float": "a number", "bool": "true or false", "timestamp": "a date"}
_NOT_TEXT = (bool, int, float, datetime.date)  # what YAML makes of unquoted no, 1.0, 2024-01-01, ...

# pydantic error type -> what was expected (formatted with the error's ctx)
_EXPECTED = {
    "int_type": "an integer",
    "int_parsing": "an integer",
    "int_from_float": "a whole number",
    "float_type": "a number",
    "float_parsing": "a number",
    "finite_number": "a finite number",
    "bool_type": "true or false",
    "bool_parsing": "true or false",
    "string_type": "a string",
    "list_type": "a list",
    "tuple_type": "a list",
    "set_type": "a list",
    "dict_type": "a mapping",
    "model_type": "a mapping",
    "model_attributes_type": "a mapping",
    "literal_error": "one of {expected}",
    "enum": "one of {expected}",
    "greater_than": "a number greater than {gt}",
    "greater_than_equal": "a number greater than or equal to {ge}",
    "less_than": "a number less than {lt}",
    "less_than_equal": "a number less than or equal to {le}",
    "multiple_of": "a multiple of {multiple_of}",
    "string_too_short": "at least {min_length} characters",
    "string_too_long": "at most {max_length} characters",
    "string_pattern_mismatch": "a string matching {pattern!r}",
}


class ConfigModel(pydantic.BaseModel):
    """Base of every configuration schema: unknown keys are errors, every number must be finite
    (``.inf`` and ``.nan`` are refused), instances are immutable."""

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class FieldError(ValueError):
    """A problem with the field at ``loc``, raised where its line is not known: in a model
    validator (``loc`` relative to that model) or while building a scenario (``loc`` from the
    document's root; :func:`locate` turns it into a :class:`ConfigError`)."""

    def __init__(self, loc: tuple, message: str):
        super().__init__(message)
        self.loc = tuple(loc)
        self.message = message


class ConfigError(Exception):
    """A problem in a configuration file.

    ``problems`` lists every problem found (sorted by line); this error's own attributes are the first's.
    ``str()`` gives one line per problem, formatted ``path:line:column: field: message``.
    """

    def __init__(
        self,
        path: str | Path,
        message: str,
        *,
        line: int | None = None,
        column: int | None = None,
        field: str | None = None,
        problems: list[ConfigError] | None = None,
    ):
        super().__init__(str(path), message)
        self.path = str(path)
        self.message = message
        self.line = line
        self.column = column
        self.field = field
        self.problems: list[ConfigError] = list(problems) if problems else [self]

    def one_line(self) -> str:
        """This problem alone (ignoring ``problems``): ``path:line:column: field: message``, or
        ``path: message`` for a file that cannot be read at all."""
        if self.line is None:
            return f"{self.path}: {self.message}"
        return f"{self.path}:{self.line}:{self.column or 1}: {self.field or DOCUMENT}: {self.message}"

    def __str__(self) -> str:
        return "\n".join(problem.one_line() for problem in self.problems)


@dataclasses.dataclass
class Marks:
    """1-based (line, column) positions in a YAML file, keyed by data path such as ``("wheels", 1, "axis")``.

    ``values`` holds where each mapping value and sequence item starts (the document itself at ``()``);
    ``keys`` holds where each mapping key starts.
    """

    values: dict[tuple, Pos] = dataclasses.field(default_factory=dict)
    keys: dict[tuple, Pos] = dataclasses.field(default_factory=dict)
    collections: set[tuple] = dataclasses.field(default_factory=set)  # paths of mappings and lists

    def nearest(self, path: tuple) -> Pos | None:
        """The mark of ``path``, else of its closest recorded ancestor."""
        for n in range(len(path), -1, -1):
            if path[:n] in self.values:
                return self.values[path[:n]]
        return None

    def of_field(self, path: tuple) -> Pos | None:
        """Where to report a problem about the field at ``path`` as a whole: its key for a
        mapping or list (whose value starts on a later line), else :meth:`nearest`."""
        if path in self.collections and path in self.keys:
            return self.keys[path]
        return self.nearest(path)


class _MarkingLoader(yaml.SafeLoader):
    """SafeLoader that records marks by data path and refuses duplicate keys and non-standard tags."""

    def __init__(self, text: str, path: str):
        super().__init__(text)
        self.path = path
        self.path_marks = Marks()
        self._walked: set[yaml.Node] = set()

    def load(self) -> Any:
        """The single document's data, or None if there is none."""
        node = self.get_single_node()
        if node is None:
            return None
        self._walk(node, ())
        return self.construct_document(node)

    def _walk(self, node: yaml.Node, path: tuple) -> None:
        self.path_marks.values[path] = _pos(node.start_mark)
        if node in self._walked:  # an alias: its contents are marked where the anchor is
            return
        self._walked.add(node)
        self._check_tag(node, path)
        if isinstance(node, yaml.ScalarNode):
            self._scalar(node, path)
        elif isinstance(node, yaml.SequenceNode):
            self.path_marks.collections.add(path)
            for index, item in enumerate(node.value):
                self._walk(item, (*path, index))
        else:
            self.path_marks.collections.add(path)
            self._check_duplicates(node, path)
            self.flatten_mapping(node)  # resolve '<<' merge keys, as construct_mapping will
            for key_node, value_node in node.value:
                key = self._key(key_node, path)
                self.path_marks.keys[(*path, key)] = _pos(key_node.start_mark)
                self._walk(value_node, (*path, key))

    def _check_duplicates(self, node: yaml.MappingNode, path: tuple) -> None:
        first: dict[Any, yaml.Node] = {}
        for key_node, _ in node.value:
            if key_node.tag == _MERGE_TAG:
                continue
            key = self._key(key_node, path)
            if key in first:
                line = first[key].start_mark.line + 1
                raise self._error(key_node, (*path, key), f"duplicate key {key!r} (first defined on line {line})")
            first[key] = key_node

    def _key(self, node: yaml.Node, path: tuple) -> Any:
        if not isinstance(node, yaml.ScalarNode):
            raise self._error(node, path, "a mapping key must be a plain name or number, not a list or mapping")
        self._check_tag(node, path)
        return self._scalar(node, path)

    def _check_tag(self, node: yaml.Node, path: tuple) -> None:
        if node.tag not in self.yaml_constructors:
            tag = node.tag.replace("tag:yaml.org,2002:", "!!")
            raise self._error(
                node, path, f"tag {tag!r} is not allowed; only plain data (mappings, lists, strings, numbers, "
                "true/false, null) is accepted"
            )

    def _scalar(self, node: yaml.ScalarNode, path: tuple) -> Any:
        try:
            return self.construct_object(node)  # cached; construct_document reuses it
        except yaml.YAMLError:
            raise
        except Exception as exc:  # e.g. 2024-02-30 looks like a date but is none
            kind = _KINDS.get(node.tag.rsplit(":", 1)[-1], node.tag)
            detail = f" ({exc})" if isinstance(exc, ValueError) else ""
            raise self._error(node, path, f"cannot read {node.value!r} as {kind}{detail}") from None

    def _error(self, node: yaml.Node, path: tuple, message: str) -> ConfigError:
        line, column = _pos(node.start_mark)
        return ConfigError(self.path, message, line=line, column=column, field=dotted_path(path))


def read_text(path: str | Path, kind: str) -> str:
    """The UTF-8 text of the file at ``path`` (a BOM dropped); ConfigError naming ``kind`` (e.g.
    "a YAML file") if it is absent, not a file, unreadable, or not UTF-8 (at the bad byte's line)."""
    path, file = str(path), Path(path)
    if not file.exists():
        raise ConfigError(path, "no such file")
    if not file.is_file():
        raise ConfigError(path, f"not a regular file; expected {kind}")
    try:
        return file.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        line = exc.object[: exc.start].count(b"\n") + 1
        column = exc.start - exc.object.rfind(b"\n", 0, exc.start)
        raise ConfigError(path, f"not UTF-8 text; expected {kind}", line=line, column=column, field=TEXT) from None
    except OSError as exc:
        raise ConfigError(path, f"cannot read file: {exc.strerror or exc}") from None


def load_yaml(path: str | Path) -> tuple[Any, Marks]:
    """Read and parse a YAML file whose top level is a mapping; return the data and its marks."""
    path = str(path)
    text = read_text(path, "a YAML file")
    try:
        loader = _MarkingLoader(text, path)
    except yaml.reader.ReaderError as exc:
        line = text.count("\n", 0, exc.position) + 1
        column = exc.position - text.rfind("\n", 0, exc.position)
        message = f"character U+{exc.character:04X} is not allowed in YAML"
        raise ConfigError(path, message, line=line, column=column, field=TEXT) from None
    try:
        data = loader.load()
    except yaml.MarkedYAMLError as exc:
        raise _syntax_error(path, exc) from None
    except RecursionError:
        raise ConfigError(path, "the document is nested too deeply", line=1, column=1, field=DOCUMENT) from None
    finally:
        loader.dispose()

    if data is None:
        raise ConfigError(path, "file is empty; expected a mapping of settings (key: value lines)", line=1, column=1, field=DOCUMENT)
    if not isinstance(data, dict):
        line, column = loader.path_marks.values[()]
        message = f"expected a mapping of settings (key: value lines) at the top level, got {_show(data)}"
        raise ConfigError(path, message, line=line, column=column, field=DOCUMENT)
    return data, loader.path_marks


def marks_of(text: str, path: str | Path) -> Marks:
    """The marks of a document's text, YAML or JSON (which YAML reads: a JSON file's problems
    are reported at their line too); empty if the text does not read as YAML."""
    try:
        loader = _MarkingLoader(text, str(path))
    except yaml.YAMLError:
        return Marks()
    try:
        loader.load()
    except (yaml.YAMLError, ConfigError, RecursionError):
        return Marks()
    finally:
        loader.dispose()
    return loader.path_marks


def validate(model_cls: type[M], data: Any, marks: Marks, path: str | Path, *, context: Any = None) -> M:
    """Validate ``data`` as ``model_cls``; on failure raise one ConfigError carrying every problem."""
    try:
        return model_cls.model_validate(data, context=context)
    except pydantic.ValidationError as exc:
        errors = exc.errors(include_url=False)
    merged: dict[tuple, list[str]] = {}  # (line, column, field) -> messages; several for union members
    for error in errors:
        where, pos, message = _problem(model_cls, data, marks, error)
        messages = merged.setdefault((*(pos or (1, 1)), dotted_path(where)), [])
        if message not in messages:
            messages.append(message)
    problems = [
        ConfigError(path, "; or ".join(messages), line=line, column=column, field=field)
        for (line, column, field), messages in merged.items()
    ]
    raise _combined(path, problems)


def _combined(path: str | Path, problems: list[ConfigError]) -> ConfigError:
    """One ConfigError carrying ``problems`` sorted by position; its own attributes are the first's."""
    problems = sorted(problems, key=lambda p: (p.line or 0, p.column or 0))
    first = problems[0]
    return ConfigError(path, first.message, line=first.line, column=first.column, field=first.field, problems=problems)


def locate(path: str | Path, marks: Marks, *errors: FieldError) -> ConfigError:
    """ConfigError(s) at the YAML positions of FieldErrors whose ``loc`` is from the document root."""
    problems = []
    for error in errors:
        line, column = marks.of_field(error.loc) or (1, 1)
        problems.append(ConfigError(path, error.message, line=line, column=column, field=dotted_path(error.loc) or DOCUMENT))
    return _combined(path, problems)


def load_model(path: str | Path, model_cls: type[M], *, context: Any = None) -> M:
    """Load a YAML file and validate it as ``model_cls``."""
    data, marks = load_yaml(path)
    return validate(model_cls, data, marks, path, context=context)


def _pos(mark: yaml.Mark) -> Pos:
    return mark.line + 1, mark.column + 1


def dotted_path(path: tuple) -> str | None:
    """``("wheels", 1, "axis")`` -> ``"wheels[1].axis"``; None for the document itself."""
    text = ""
    for part in path:
        text += f"[{part}]" if type(part) is int else f".{part}" if text else str(part)
    return text or None


def _show(value: Any) -> str:
    """A value as the user wrote it in YAML, for 'got ...'."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, datetime.date):
        return value.isoformat()
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _syntax_error(path: str, exc: yaml.MarkedYAMLError) -> ConfigError:
    mark = exc.problem_mark or exc.context_mark
    message = exc.problem or exc.context or "invalid YAML"
    if exc.problem and exc.context and exc.problem.startswith("but "):  # "expected X" "but found Y"
        message = f"{exc.context}, {exc.problem}"
    elif exc.problem and exc.context and exc.context_mark:
        message += f" ({exc.context} starting on line {exc.context_mark.line + 1})"
    line, column = _pos(mark) if mark else (1, 1)
    return ConfigError(path, f"invalid YAML: {message}", line=line, column=column, field=SYNTAX)


def _problem(model_cls: type, data: Any, marks: Marks, error: dict) -> tuple[tuple, Pos | None, str]:
    """One pydantic error as (data path, mark, message)."""
    kind, loc, ctx = error["type"], tuple(error["loc"]), error.get("ctx") or {}
    if isinstance(ctx.get("error"), FieldError):  # a model-level check about one of its fields
        where = _in_data(loc, data)[0] + ctx["error"].loc  # named in full even where a default stands
        return where, marks.of_field(where), " ".join(ctx["error"].message.splitlines())
    where, node = _in_data(loc, data)
    pos = marks.nearest(where)
    if kind == "missing":
        name = loc[-1]
        where = (*where, name)
        if isinstance(name, str):
            message = f"missing required field {name!r}"
        else:  # a fixed-length tuple given too few items
            message = f"too few items: item [{name}] is missing"
    elif kind == "union_tag_not_found":
        name = ctx["discriminator"].strip("'")
        where = (*where, name)
        message = f"missing required field {name!r}"
    elif kind == "union_tag_invalid":
        name = ctx["discriminator"].strip("'")
        if isinstance(node, dict) and name in node:
            where = (*where, name)
            pos = marks.nearest(where)
        message = f"expected one of {ctx['expected_tags']}, got {_show(ctx['tag'])}"
    elif kind == "extra_forbidden":
        pos = marks.keys.get(where, pos)
        message = _unknown_field(model_cls, loc)
    else:
        message = _describe(error)
    return where, pos, message


def _in_data(loc: tuple, data: Any) -> tuple[tuple, Any]:
    """The part of a pydantic ``loc`` that exists in ``data`` (dropping union member tags), and the node there."""
    where, node = [], data
    for part in loc:
        if (isinstance(node, dict) and part in node) or (
            isinstance(node, list) and type(part) is int and 0 <= part < len(node)
        ):
            where.append(part)
            node = node[part]
    return tuple(where), node


def _describe(error: dict) -> str:
    """Plain wording for a pydantic error other than missing/extra/union-tag ones."""
    kind, ctx, value, msg = error["type"], error.get("ctx") or {}, error.get("input"), error["msg"]
    if kind in ("value_error", "assertion_error"):
        return " ".join(msg.removeprefix("Value error, ").removeprefix("Assertion failed, ").splitlines())
    if kind in ("too_short", "too_long"):
        bound = ctx["min_length"] if kind == "too_short" else ctx["max_length"]
        limit = "at least" if kind == "too_short" else "at most"
        actual = ctx.get("actual_length")
        return f"expected {limit} {_items(bound)}" + (f", got {_items(actual)}" if actual is not None else "")
    if kind in _EXPECTED:
        message = f"expected {_EXPECTED[kind].format(**ctx)}, got {_show(value)}"
        if kind == "string_type" and isinstance(value, _NOT_TEXT):
            message += " (put it in quotes to keep it as text)"
        return message
    if msg.startswith("Input should be "):
        return f"expected {msg.removeprefix('Input should be ')}, got {_show(value)}"
    return msg


def _items(n: int) -> str:
    return f"{n} item" if n == 1 else f"{n} items"


def _unknown_field(model_cls: type, loc: tuple) -> str:
    name = loc[-1]
    message = f"unknown field {name!r}"
    owner = _model_at(model_cls, loc[:-1])
    if owner is None:
        return message
    allowed = sorted(_input_name(field, info) for field, info in owner.model_fields.items())
    message += f" (allowed fields: {', '.join(allowed)})"
    close = difflib.get_close_matches(str(name), allowed, n=1)
    return message + (f"; did you mean {close[0]!r}?" if close else "")


def _model_at(model_cls: type, loc: tuple) -> type[pydantic.BaseModel] | None:
    """The model class that validates the mapping at pydantic location ``loc``, or None if unclear."""
    tp, rest = model_cls, list(loc)
    while True:
        tp = _unwrap(tp)
        if _is_union(tp):  # pydantic names the union member next: a class name or a discriminator tag
            if not rest:
                return None
            tag = rest.pop(0)
            tp = next((m for m in get_args(tp) if _is_model(m) and _has_tag(m, tag)), None)
        elif not rest:
            return tp if _is_model(tp) else None
        else:
            tp = _child_type(tp, rest.pop(0))
        if tp is None:
            return None


def _child_type(tp: Any, part: Any) -> Any:
    if _is_model(tp):
        return next((i.annotation for f, i in tp.model_fields.items() if part in (f, _input_name(f, i))), None)
    origin, args = get_origin(tp), get_args(tp)
    if origin is tuple and args and args[-1] is not Ellipsis:
        return args[part] if type(part) is int and part < len(args) else None
    if origin in (list, tuple, set, frozenset, collections.abc.Sequence) and args:
        return args[0]
    if origin in (dict, collections.abc.Mapping) and args:
        return args[1]
    return None


def _unwrap(tp: Any) -> Any:
    """Strip ``Annotated`` and ``Optional`` wrappers."""
    while True:
        if get_origin(tp) is Annotated:
            tp = get_args(tp)[0]
        elif _is_union(tp) and len(members := [m for m in get_args(tp) if m is not type(None)]) == 1:
            tp = members[0]
        else:
            return tp


def _is_union(tp: Any) -> bool:
    return get_origin(tp) in (typing.Union, types.UnionType)


def _is_model(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, pydantic.BaseModel)


def _has_tag(model: type[pydantic.BaseModel], tag: Any) -> bool:
    """Whether pydantic's union-member ``tag`` names ``model``: its class name or a Literal field value."""
    if model.__name__ == tag:
        return True
    annotations = (_unwrap(info.annotation) for info in model.model_fields.values())
    return any(get_origin(a) is Literal and tag in get_args(a) for a in annotations)


def _input_name(field: str, info: pydantic.fields.FieldInfo) -> str:
    """The key a field is given by in the input."""
    alias = info.validation_alias
    return alias if isinstance(alias, str) else info.alias or field
