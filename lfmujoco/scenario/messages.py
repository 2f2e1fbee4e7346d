"""A pydantic ValidationError of a scenario as one message that names each dotted key
(``formation.k.0: must be > 0, got -1.0``)."""

from __future__ import annotations

import types
import typing
from typing import Annotated, Union

from pydantic import BaseModel, ValidationError


def _fields_of(model: type[BaseModel], loc: tuple) -> list[str]:
    """The allowed keys of the table at ``loc`` (for unknown-key messages)."""
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part)
        if field is None:
            return []
        ann = field.annotation
        for cand in _model_types(ann):
            model = cand
            break
        else:
            return []
    return sorted(model.model_fields)


def _model_types(annotation):
    args = getattr(annotation, "__args__", ())
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        yield annotation
    for a in args:
        yield from _model_types(a)


def _field_names(root: type[BaseModel]) -> set[str]:
    """The keys of ``root`` and of every section under it, walked from the root (so that a
    new section needs no list here)."""
    names, seen, todo = set(), set(), [root]
    while todo:
        model = todo.pop()
        if model in seen:
            continue
        seen.add(model)
        names |= set(model.model_fields)
        for field in model.model_fields.values():
            todo.extend(_model_types(field.annotation))
    return names


def _fixed_length(root: type[BaseModel], loc: tuple) -> int | None:
    """N where the key at ``loc`` is a list of exactly N values (a fixed-length tuple such
    as ``Vec3``), else None."""
    def members(ann):  # the types a value may take, through Optional, Union and Annotated
        origin = typing.get_origin(ann)
        if origin is Annotated:
            yield from members(typing.get_args(ann)[0])
        elif origin is Union or origin is types.UnionType:
            for a in typing.get_args(ann):
                yield from members(a)
        else:
            yield ann

    model, ann = root, None
    for part in loc:
        if isinstance(part, int):
            continue  # an entry of a list of tables ([[faults]], formation.followers)
        field = model.model_fields.get(part) if model is not None else None
        if field is None:
            return None
        ann = field.annotation
        model = next(_model_types(ann), None)
    lengths = {len(typing.get_args(t)) for t in members(ann)
               if typing.get_origin(t) is tuple and Ellipsis not in typing.get_args(t)}
    return lengths.pop() if len(lengths) == 1 else None


def _wrong_length(root: type[BaseModel], kind: str, loc: tuple, value) -> tuple[tuple, int] | None:
    """(the key's loc, N) where a pydantic error is a list of N values given another number
    of them: too short, pydantic reports each absent entry as missing (``key.3``); too long,
    as ``too_long``. Else None."""
    if kind == "missing" and loc and isinstance(loc[-1], int):
        where = loc[:-1]
    elif kind == "too_long":
        where = loc
    else:
        return None
    needs = _fixed_length(root, where)
    if needs is None or not isinstance(value, (list, tuple)) or len(value) == needs:
        return None
    return where, needs


def format_errors(exc: ValidationError, root: type[BaseModel]) -> str:
    """One line per problem of ``exc`` (raised validating the model ``root``), the most
    specific first: ``formation.k.0: must be > 0, got -1.0``.

    A value that may take several forms (a number or a list; true, false or "auto") fails
    each branch of its union: the branches' tags (``bool``, ``constrained-float``) are left
    out of the key, and the messages for one key are joined."""
    fields = _field_names(root)
    problems: dict[str, dict] = {}
    for err in exc.errors():
        kind = err["type"]
        if kind == "extra_forbidden":  # the last part is the user's unknown key itself
            loc = tuple(p for p in err["loc"][:-1] if isinstance(p, int) or p in fields) + (err["loc"][-1],)
        else:
            loc = tuple(p for p in err["loc"] if isinstance(p, int) or p in fields)
        key = ".".join(str(p) for p in loc) or "scenario"
        wrong = _wrong_length(root, kind, loc, err.get("input"))
        if wrong is not None:  # one line for the list, not one per absent entry; before its entries' own
            where, needs = wrong
            text = (f"{'.'.join(str(p) for p in where)} needs {needs} values, got {len(err['input'])}: "
                    f"{list(err['input'])!r}")
            problems.setdefault(text, {"len": len(where) + 2, "msgs": None, "input": None, "text": text})
            continue
        if kind == "extra_forbidden":
            text = f"unknown key {key}; allowed keys in this table: {_fields_of(root, loc)}"
        elif kind == "missing":
            text = f"missing required key {key}"
        elif kind == "value_error":
            msg = str(err["msg"]).removeprefix("Value error, ")
            text = msg if key == "scenario" or msg.startswith(key) or "." in msg.split(" ")[0] else f"{key}: {msg}"
        else:
            entry = problems.setdefault(key, {"len": len(loc), "msgs": [], "input": err.get("input"), "text": None})
            msg = err["msg"][0].lower() + err["msg"][1:]
            if msg not in entry["msgs"]:
                entry["msgs"].append(msg)
            continue
        problems.setdefault(text, {"len": len(loc), "msgs": None, "input": None, "text": text})
    lines = []
    for key, p in sorted(problems.items(), key=lambda kv: -kv[1]["len"]):
        lines.append(p["text"] if p["text"] else f"{key}: {' / '.join(p['msgs'])}, got {p['input']!r}")
    return lines[0] if len(lines) == 1 else lines[0] + f" (and {len(lines) - 1} more: " + "; ".join(lines[1:]) + ")"
