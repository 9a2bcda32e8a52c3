"""One LaTeX table style for every table the library writes (booktabs, math in math mode).

:func:`math_text` turns the library's plain-text statements into LaTeX: Greek
names (``kappa``, ``eta``, ``rho``, ...), subscripts and superscripts, ``<=``,
numbers in scientific notation and ``x^T`` go into math mode; the characters
special to LaTeX are escaped.  :func:`booktabs_table` lays out a header and rows.

>>> math_text("eta = 0.001 > bound 1.2e-07")
'$\\\\eta = 0.001 > \\\\mathrm{bound}\\\\ 1.2 \\\\times 10^{-7}$'
>>> math_text("K(0) in M^r, kappa >= 3")
'$K(0)\\\\ \\\\mathrm{in}\\\\ M^{r}, \\\\kappa \\\\geq 3$'
>>> print(booktabs_table(["a", "b"], [["x_1", "50%"]]))
\\begin{tabular}{ll}
\\toprule
a & b \\\\
\\midrule
$x_{1}$ & 50\\% \\\\
\\bottomrule
\\end{tabular}
"""
from __future__ import annotations

import re
from typing import Iterable, Sequence

__all__ = ["escape", "math_text", "booktabs_table"]

_GREEK = ("alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "kappa", "lambda", "mu", "nu",
          "xi", "pi", "rho", "sigma", "tau", "phi", "chi", "psi", "omega", "Gamma", "Delta", "Lambda", "Xi",
          "Sigma", "Phi", "Psi", "Omega")
_SPECIAL = {"&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_", "{": r"\{", "}": r"\}",
            "~": r"\textasciitilde{}", "^": r"\textasciicircum{}", "\\": r"\textbackslash{}"}


def escape(text: str) -> str:
    """``text`` with LaTeX's special characters escaped (for text mode)."""
    return "".join(_SPECIAL.get(ch, ch) for ch in str(text))


_TOKEN = re.compile(r"(\d+(?:\.\d+)?(?:[eE][-+]?\d+)?|[A-Za-z]+|<=|>=|!=|[^\sA-Za-z\d])|(\s+)")


def _math_token(tok: str, words: list[str]) -> str:
    if re.fullmatch(r"\d+(?:\.\d+)?[eE][-+]?\d+", tok):
        mant, exp = re.split(r"[eE]", tok)
        return f"{mant} \\times 10^{{{int(exp)}}}"
    if tok in _GREEK:
        return "\\" + tok
    if tok in ("<=", ">=", "!="):
        return {"<=": r"\leq", ">=": r"\geq", "!=": r"\neq"}[tok]
    if tok in ("%", "&", "#", "$", "{", "}"):
        return "\\" + tok
    if tok == "~":
        return r"\sim"
    if tok == "\\":
        return r"\backslash"
    if re.fullmatch(r"[A-Za-z]{2,}", tok):
        return f"\\mathrm{{{tok}}}"
    return tok


def math_text(text: str) -> str:
    """Plain text of the library (statements, reasons) as LaTeX in math mode (see the module docstring)."""
    text = str(text)
    out: list[str] = []
    pending_space = False
    parts = _TOKEN.findall(text)
    words: list[str] = []
    k = 0
    while k < len(parts):
        tok, space = parts[k]
        if space:
            pending_space = True
            k += 1
            continue
        if tok in ("_", "^") and k + 1 < len(parts) and parts[k + 1][0]:
            nxt = _math_token(parts[k + 1][0], words)
            piece = f"{tok}{{{nxt}}}"
            if pending_space:
                out.append("\\ ")
            out.append(piece)
            pending_space = False
            k += 2
            continue
        piece = _math_token(tok, words)
        if pending_space and out:
            prev = out[-1]
            # a space between two words or a word and a number is kept; around operators it is not needed
            ops = ("\\leq", "\\geq", "\\neq", "\\times", "\\sim")
            if re.search(r"[A-Za-z\d})]$", prev) and re.match(r"^[\\A-Za-z\d(]", piece) \
                    and not piece.startswith(ops) and not prev.endswith(ops):
                out.append("\\ ")
            else:
                out.append(" ")
        out.append(piece)
        pending_space = False
        k += 1
    return "$" + "".join(out).strip() + "$" if out else ""


def booktabs_table(header: Sequence[str], rows: Iterable[Sequence[str]], *, align: str | None = None,
                   math: bool = True) -> str:
    """A ``tabular`` with booktabs rules; cells become :func:`math_text` (``math=True``) or escaped
    text.  Header cells are escaped text."""
    rows = [list(r) for r in rows]
    align = align or "l" * len(header)
    fmt = math_text if math else escape
    lines = [f"\\begin{{tabular}}{{{align}}}", r"\toprule", " & ".join(escape(h) for h in header) + r" \\",
             r"\midrule"]
    for r in rows:
        lines.append(" & ".join(_cell(c, fmt) for c in r) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines)


def _cell(c: str, fmt) -> str:
    c = str(c)
    if re.fullmatch(r"[A-Za-z]+", c) and c not in _GREEK:          # a plain word stays text
        return c
    if re.fullmatch(r"[\d.]+%", c):
        return escape(c)
    return fmt(c)
