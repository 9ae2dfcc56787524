"""No function in motionkit/ or cli/ longer than 60 lines of code (docstring, blank and comment lines excluded)."""

from __future__ import annotations

import ast
import io
import tokenize
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LIMIT = 60


def _code_lines(source: str) -> set:
    """Line numbers that hold code (not blank, not only a comment)."""
    lines = set()
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        if token.type not in (tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT,
                              tokenize.ENDMARKER):
            lines.update(range(token.start[0], token.end[0] + 1))
    return lines


def function_lengths(path: Path):
    """``(qualified name, lines of code)`` of every function in ``path``."""
    source = path.read_text(encoding="utf-8")
    code = _code_lines(source)
    tree = ast.parse(source)
    results = []

    def visit(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                body = child.body
                docstring = set()
                if body and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None), ast.Constant) \
                        and isinstance(body[0].value.value, str):
                    docstring = set(range(body[0].lineno, body[0].end_lineno + 1))
                first = child.lineno  # the def line: decorators (click options) are not the body
                span = set(range(first, child.end_lineno + 1))
                results.append((f"{prefix}{child.name}", len((span & code) - docstring)))
                visit(child, f"{prefix}{child.name}.")
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.")

    visit(tree, "")
    return results


def test_the_counter_counts_code_not_docstrings(tmp_path):
    sample = tmp_path / "sample.py"
    sample.write_text('def f(x):\n    """Doc.\n\n    More doc.\n    """\n    # a comment\n\n    y = (x +\n         1)\n    return y\n')
    assert function_lengths(sample) == [("f", 4)]


def test_no_function_is_longer_than_60_lines():
    offenders = []
    for folder in ("motionkit", "cli"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            for name, length in function_lengths(path):
                if length > LIMIT:
                    offenders.append(f"{path.relative_to(ROOT)}:{name} ({length} lines)")
    assert not offenders, "functions over 60 lines of code:\n" + "\n".join(offenders)
