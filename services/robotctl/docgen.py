"""The generated parts of docs/interfaces.md: the bus key table and the robotctl verb table.

    python -m robotctl.docgen docs/interfaces.md           # rewrite the generated blocks (make docs)
    python -m robotctl.docgen docs/interfaces.md --check   # exit 1 if they are stale (make check)

The key table comes from the key registry (services/runtime/keys.py), the verb table from robotctl's
own argument parser; each sits between its BEGIN and END markers, the rest of the file is by hand.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from runtime import keys


def _markers(what: str, source: str) -> tuple[str, str]:
    return (f"<!-- BEGIN GENERATED: {what}, from {source} by `make docs`; do not edit -->",
            f"<!-- END GENERATED: {what} -->")


def _type_name(t) -> str:
    return f"`{t.DESCRIPTOR.full_name}`" if t is not None else "(no payload)"


def key_table(registry: tuple[keys.KeySpec, ...] = keys.REGISTRY) -> str:
    """The markdown table of every registered key."""
    rows = ["| key | kind | message (reply) | publisher | QoS | what |", "|---|---|---|---|---|---|"]
    for spec in registry:
        msg = _type_name(spec.msg_type)
        if spec.reply_type is not None:
            msg += f" ({_type_name(spec.reply_type)})"
        pub = "each service" if spec.publisher == keys.SERVICE else f"`{spec.publisher}`"
        if spec.operator:
            pub += " + operator tools"
        doc = spec.doc
        if spec.sim_only:
            doc = (doc + "; " if doc else "") + "simulation: for evaluation and tools, no service may subscribe"
        rows.append(f"| `{spec.pattern}` | {spec.kind.value} | {msg} | {pub} | {spec.qos.value} | {doc} |")
    return "\n".join(rows)


def _walk(parser: argparse.ArgumentParser, prefix: str) -> list[tuple[str, str, str]]:
    """(verb path, usage arguments, help) of every leaf verb under `parser`."""
    out = []
    for action in parser._actions:  # argparse keeps its sub-parsers here; there is no public accessor
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help or "" for a in action._choices_actions}
            for name, sub in action.choices.items():
                path = f"{prefix} {name}".strip()
                leaves = _walk(sub, path)
                if leaves:
                    out += leaves
                else:
                    # format_usage() wraps at the terminal's width; the table must not depend on it
                    fmt = sub.formatter_class(prog=sub.prog, width=10_000)
                    fmt.add_usage(sub.usage, sub._actions, sub._mutually_exclusive_groups)
                    usage = " ".join(fmt.format_help().split(path, 1)[-1].split())
                    out.append((path, usage.removeprefix("[-h]").strip(), helps.get(name, "")))
    return out


def verb_table() -> str:
    """The markdown table of every robotctl verb (from its parser: `robotctl VERB --help` has the rest)."""
    from robotctl.__main__ import build_parser

    rows = ["| verb | arguments | what |", "|---|---|---|"]
    for path, usage, what in _walk(build_parser(), ""):
        usage = usage.replace("|", "\\|")
        rows.append(f"| `robotctl {path}` | `{usage}` | {what} |" if usage else f"| `robotctl {path}` | | {what} |")
    return "\n".join(rows)


BLOCKS = (("bus keys", "services/runtime/keys.py", key_table), ("robotctl verbs", "robotctl's parser", verb_table))


def render(text: str, path: str = "docs/interfaces.md") -> str:
    """`text` with each generated block between its markers replaced by the current table."""
    for what, source, make in BLOCKS:
        begin, end = _markers(what, source)
        if begin not in text or end not in text:
            raise ValueError(f"{path}: the markers of the generated {what} table are missing:\n{begin}\n{end}")
        head, rest = text.split(begin, 1)
        _, tail = rest.split(end, 1)
        text = f"{head}{begin}\n{make()}\n{end}{tail}"
    return text


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("path", type=Path)
    p.add_argument("--check", action="store_true", help="fail if the file is not what `make docs` writes")
    args = p.parse_args(argv)
    try:
        text = args.path.read_text()
        new = render(text, str(args.path))
    except (OSError, ValueError) as e:
        print(f"docgen: {e}", file=sys.stderr)
        return 2
    if args.check:
        if new != text:
            print(f"docgen: {args.path} is stale: its bus key or robotctl verb table differs from the code "
                  "(services/runtime/keys.py, robotctl's parser); run `make docs` and commit the result",
                  file=sys.stderr)
            return 1
        return 0
    if new != text:
        args.path.write_text(new)
        print(f"docgen: {args.path} updated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
