"""A griffe extension for the API pages: the package's docstrings are written in reST
(``code``, :func:`name`, ``text::`` literal blocks, simple tables), the site in Markdown.

It rewrites each docstring before mkdocstrings renders it:

- ``:role:`~pkg.mod.Name``` -> ``Name`` as code (``pkg.mod.Name`` without the ``~``);
- a paragraph ending in ``::`` ends in ``:`` (its indented block stays a code block);
- a simple table (``====  ====`` borders) becomes a Markdown table;
- doctests and literal blocks become fenced code blocks, definition lists Markdown ones; in a
  literal block of prose (a layer table, a synopsis) the ``code`` marks are dropped, as they
  would show as two backticks; an indented block after a paragraph (reST's block quote, a table
  of names) becomes such a block too;
- "(issue 12)" and the like are dropped: the site's readers have no issue tracker.

It only changes what the site shows; the docstrings in ``src/`` stay as they are.
"""

from __future__ import annotations

import ast
import re
import textwrap

import griffe

_ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|data|attr|obj|exc|const):`([^`]+)`")
_BORDER = re.compile(r"^(\s*)(=+)((?:\s+=+)+)\s*$")


_ISSUE = r"issues? \d+(?:,? items? [\d, -]+\d)?"


def _drop_issue_numbers(text: str) -> str:
    """The docstrings cite the project's issue numbers; the site's readers have no tracker."""
    text = re.sub(rf"\s*\({_ISSUE}\)", "", text)
    text = re.sub(rf"\({_ISSUE}[;,]\s*", "(", text)
    text = re.sub(rf"[;,]\s*{_ISSUE}\)", ")", text)
    return text


def _role(m: re.Match) -> str:
    target = m.group(1).strip()
    titled = re.fullmatch(r"(.+?)\s*<(.+)>", target)
    if titled:
        return f"`{titled.group(1)}`"
    target = re.sub(r"\s+", "", target)
    if target.startswith("~"):
        target = target[1:].rsplit(".", 1)[-1]
    return f"`{target}`"


def _columns(border: str) -> list[tuple[int, int]]:
    """(start, end) of each column of a border line; the last column runs to the line's end."""
    spans = [(m.start(), m.end()) for m in re.finditer(r"=+", border)]
    return [(a, spans[i + 1][0] if i + 1 < len(spans) else 10**6) for i, (a, _) in enumerate(spans)]


def _cells(line: str, cols: list[tuple[int, int]]) -> list[str]:
    return [line[a:b].strip() for a, b in cols]


def _md_row(cells: list[str]) -> str:
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def _table(lines: list[str], start: int) -> tuple[list[str], int] | None:
    """The simple table whose top border is ``lines[start]``: (Markdown lines, next index)."""
    m = _BORDER.match(lines[start])
    if not m:
        return None
    indent = len(m.group(1))
    cols = _columns(lines[start][indent:])
    borders, rows, i = [start], [], start + 1
    sections: list[list[list[str]]] = [[]]
    while i < len(lines):
        line = lines[i]
        if _BORDER.match(line):
            borders.append(i)
            i += 1
            # a table ends at a border followed by a blank line or the end
            if len(borders) >= 2 and (i >= len(lines) or not lines[i].strip()):
                break
            sections.append([])
            continue
        if not line.strip():
            return None  # not a simple table after all
        cells = _cells(line[indent:], cols)
        if sections[-1] and not cells[0]:  # a continuation line: append to the row above
            prev = sections[-1][-1]
            for j, c in enumerate(cells):
                if c:
                    prev[j] = f"{prev[j]} {c}".strip()
        else:
            sections[-1].append(cells)
        i += 1
    sections = [s for s in sections if s]
    if not sections:
        return None
    if len(sections) >= 2:
        header, body = sections[0], [r for s in sections[1:] for r in s]
        head = [" ".join(h[j] for h in header).strip() for j in range(len(cols))]
    else:
        head, body = [""] * len(cols), sections[0]
    rows = [_md_row(head), "|" + "|".join("---" for _ in cols) + "|"]
    rows += [_md_row(r) for r in body]
    return [" " * indent + r for r in rows], i


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def _language(block: list[str]) -> str:
    """``pycon`` for a doctest, ``python`` for code that parses, else ``text``."""
    code = "\n".join(block)
    if block and block[0].lstrip().startswith(">>>"):
        return "pycon"
    try:
        ast.parse(code)
    except SyntaxError:
        return "text"
    return "python"


def _fence(block: list[str], indent: int) -> list[str]:
    block = textwrap.dedent("\n".join(block)).splitlines()
    while block and not block[-1].strip():
        block.pop()
    while block and not block[0].strip():
        block.pop(0)
    pad = " " * indent
    language = _language(block)
    if language == "text":  # a table or synopsis in prose: its ``code`` marks are not code
        plain = re.sub(r"``([^`]+)``", r"\1", "\n".join(block))  # a span may cross lines
        block = _ROLE.sub(lambda m: _role(m).strip("`"), plain).split("\n")
    return [pad + "```" + language, *(pad + b if b else b for b in block), pad + "```"]


def _literal_block(lines: list[str], i: int, base: int) -> tuple[list[str], int]:
    """The lines indented deeper than ``base`` from ``lines[i]`` on (blank lines inside)."""
    block: list[str] = []
    while i < len(lines) and (not lines[i].strip() or _indent(lines[i]) > base):
        block.append(lines[i])
        i += 1
    return block, i


_LIST_ITEM = re.compile(r"\s*(?:[-*+]|\d+[.)])\s")


def _is_term(lines: list[str], i: int, after_item: bool) -> bool:
    """Whether ``lines[i]`` is the term of a reST definition list: after a blank line or
    another item, not a list item, not a literal block's intro, and followed by a line
    indented deeper."""
    line = lines[i]
    return (bool(line.strip()) and (i == 0 or after_item or not lines[i - 1].strip())
            and i + 1 < len(lines) and bool(lines[i + 1].strip())
            and _indent(lines[i + 1]) > _indent(line)
            and not _LIST_ITEM.match(line) and not line.rstrip().endswith("::")
            and not _BORDER.match(line))


def _is_quoted_block(lines: list[str], i: int, out: list[str]) -> bool:
    """Whether ``lines[i]`` starts a block indented 4 or more past the paragraph before it,
    after a blank line: reST's block quote, which this package writes for tables of names
    (Markdown would show it as code with its reST marks)."""
    before = [o for o in out if o.strip()]
    if not lines[i].strip() or i == 0 or lines[i - 1].strip() or not before:
        return False
    prev = before[-1]
    return (_indent(lines[i]) >= _indent(prev) + 4 and not prev.lstrip().startswith("```")
            and not _LIST_ITEM.match(prev))


def to_markdown(text: str) -> str:
    """The docstring ``text`` (reST as this package writes it) as Markdown."""
    # after the tables: a role or a dropped issue number changes a line's width
    return _drop_issue_numbers(_ROLE.sub(_role, "\n".join(_convert(text.splitlines()))))


def _convert(lines: list[str]) -> list[str]:
    """The block structure: tables, doctests, literal blocks, definition lists."""
    out: list[str] = []
    i = 0
    after_item = False  # the line before ended a definition list item
    while i < len(lines):
        line = lines[i]
        if line.strip() and not _is_term(lines, i, after_item):
            after_item = False
        if _is_quoted_block(lines, i, out):  # an indented block with no "::": a layer table
            base = _indent(next(o for o in reversed(out) if o.strip()))
            block, i = _literal_block(lines, i, base)
            out.extend(_fence(block, base))
            out.append("")
            continue
        if line.lstrip().startswith(">>>") and (i == 0 or not lines[i - 1].strip()):
            block = []  # a doctest: up to the next blank line
            while i < len(lines) and lines[i].strip():
                block.append(lines[i])
                i += 1
            out.extend(_fence(block, _indent(block[0])))
            out.append("")
            continue
        if _BORDER.match(line):
            t = _table(lines, i)
            if t is not None:
                if out and out[-1].strip():
                    out.append("")
                out.extend(t[0])
                out.append("")
                i = t[1]
                continue
        if _is_term(lines, i, after_item):  # a definition list item: term, indented body
            body, i = _literal_block(lines, i + 1, _indent(line))
            after_item = True
            aligned = re.match(r"(\s*)(\S+)(\s{2,})(\S.*)$", line)
            if aligned and body and _indent(body[0]) == aligned.end(3):
                # "name   text" with the text's next lines aligned under it: the term is name
                line = aligned.group(1) + aligned.group(2)
                body = [" " * aligned.end(3) + aligned.group(4), *body]
            body = _convert(textwrap.dedent("\n".join(body)).strip("\n").splitlines())
            while body and not body[-1].strip():
                body.pop()
            pad = " " * _indent(line)
            out.extend([line, *(pad + (":   " if k == 0 else "    ") + b if b else b
                                for k, b in enumerate(body)), ""])
            continue
        stripped = line.rstrip()
        if stripped.endswith("::") and (i + 1 >= len(lines) or not lines[i + 1].strip()):
            stripped = stripped[:-2].rstrip()
            out.append(stripped + ":" if stripped else "")
            # the paragraph's indentation is its first line's
            j = len(out) - 1
            while j > 0 and out[j - 1].strip():
                j -= 1
            base = _indent(out[j]) if stripped else _indent(line)
            block, i = _literal_block(lines, i + 1, base)
            if any(b.strip() for b in block):
                out.append("")
                out.extend(_fence(block, base))
                out.append("")
            continue
        out.append(line)
        i += 1
    return out


def _setting_call(node) -> ast.Call | None:
    """The ``_setting(default, doc, unit, ...)`` call a config field is assigned, if any."""
    value = getattr(node, "value", None)
    if isinstance(value, ast.Call) and getattr(value.func, "id", None) == "_setting":
        return value
    return None


def _setting_doc(call: ast.Call) -> str:
    """The setting's one-line doc, its unit and its constraints, from the call's arguments."""
    args = [a.value if isinstance(a, ast.Constant) else None for a in call.args]
    doc = args[1] if len(args) > 1 and isinstance(args[1], str) else ""
    unit = args[2] if len(args) > 2 and isinstance(args[2], str) else ""
    words = {"ge": ">=", "gt": ">", "le": "<=", "lt": "<"}
    limits = [f"{words[k.arg]} {ast.unparse(k.value)}" for k in call.keywords if k.arg in words]
    notes = [f"unit: {unit}"] if unit and unit != "1" else []
    notes += [f"allowed: {', '.join(limits)}"] if limits else []
    # code spans: a doc's "[-a, a]" next to a "[...]" would read as a Markdown link
    doc = re.sub(r"(\[[^\]]*\])", r"`\1`", doc)
    return doc + (f" ({'; '.join(notes)})" if notes else "")


class RstDocstrings(griffe.Extension):
    """Rewrite every docstring to Markdown when griffe loads it (see the module docstring),
    and show a config setting (``x: float = _setting(0.1, "doc", "unit", ge=0)``) as
    ``x: float = 0.1`` with its doc, unit and range as the attribute's docstring."""

    def on_instance(self, *, node, obj, agent, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = to_markdown(obj.docstring.value)

    def on_attribute_instance(self, *, node, attr, agent, **kwargs) -> None:
        call = _setting_call(node)
        if call is None or not call.args:
            return
        attr.value = ast.unparse(call.args[0])
        if attr.docstring is None:
            attr.docstring = griffe.Docstring(_setting_doc(call), parent=attr)
