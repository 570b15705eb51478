"""How ``activeview fit``'s command line reaches jsonargparse, and how its errors come back.

jsonargparse reports a bad value of a nested class as a many-line union-type report;
:func:`config_error` reduces it to the innermost message after its key.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator

from jsonargparse import Namespace

NOISE = (
    "Does not validate against any of the Union subtypes",
    "Subtypes:",
    "Errors:",
    "Given value",
    "Expected a <class 'NoneType'>",
    "Problem with given class_path",
    "Parser key",
)


def nest_null_overrides(args: list[str]) -> list[str]:
    """``--model.init_args.a.b null`` as ``--model.init_args.a '{"b": null}'``.

    jsonargparse cannot null an optional dataclass nested in a class's ``init_args`` from its
    dotted key (it reads the value as a class path), but merges the parent's JSON form.
    """
    out: list[str] = []
    index = 0
    while index < len(args):
        key, value, used = args[index], None, 1
        if "=" in key:
            key, value = key.split("=", 1)
        elif index + 1 < len(args):
            value, used = args[index + 1], 2
        parent, _, name = key.rpartition(".")
        if value == "null" and key.startswith("--") and ".init_args." in parent:
            out += [parent, json.dumps({name: None})]
            index += used
        else:
            out.append(args[index])
            index += 1
    return out


def config_error(text: str, config: Namespace | None = None) -> str:
    """A jsonargparse error report in one line: the innermost message, after its key.

    The key is the report's ``Parser key`` path, else the config entry whose value the
    innermost ``Given value`` shows (found in ``config``).
    """
    lines = [line.strip().removeprefix("- ").strip() for line in text.splitlines()]
    message = next((line for line in lines if line and not line.startswith(NOISE)), lines[0])
    keys = re.findall(r'Parser key "([^"]+)"', text)
    given = re.findall(r"^(\s*)Given value: (.*)$", text, flags=re.MULTILINE)
    if not keys and given and config is not None:
        innermost = max(given, key=lambda match: len(match[0]))[1]
        keys = [key for key, value in _walk(config, "") if str(value) == innermost][:1]
    key = ".".join(keys)
    if not key or key.rpartition(".")[2] in message:
        return message
    return f"{key}: {message}"


def _walk(namespace: Namespace, prefix: str) -> Iterator[tuple[str, Namespace]]:
    for name, value in vars(namespace).items():
        if isinstance(value, Namespace):
            yield f"{prefix}{name}", value
            yield from _walk(value, f"{prefix}{name}.")
