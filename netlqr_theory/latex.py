"""One LaTeX table style for every table the library writes (booktabs, math in math mode).

:func:`math_text` turns the library's plain-text statements into LaTeX: Greek
names (``kappa``, ``eta``, ``rho``, ...), subscripts and superscripts, ``<=``,
numbers in scientific notation and ``x^T`` go into math mode; the characters
special to LaTeX are escaped.  :func:`booktabs_table` lays out a header and rows.

>>> print(math_text("eta = 0.001 exceeds the bound 1.2e-07 (as printed)"))
$\\eta = 0.001$ exceeds the bound $1.2 \\times 10^{-7}$ (as printed)
>>> print(math_text("K(0) in M^r, kappa >= 3"))
$K(0)$ in $M^{r}$, $\\kappa \\geq 3$
>>> print(math_text("system.Q_positive_definite = False; Lemma 2's hypotheses"))
system.Q\\_positive\\_definite $=$ False; Lemma 2's hypotheses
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
            "~": r"\textasciitilde{}", "^": r"\textasciicircum{}", "\\": r"\textbackslash{}",
            "|": r"\textbar{}", "<": r"\textless{}", ">": r"\textgreater{}"}


def escape(text: str) -> str:
    """``text`` with LaTeX's special characters escaped (for text mode)."""
    return "".join(_SPECIAL.get(ch, ch) for ch in str(text))


#: A name with two or more underscores (``Q_positive_definite``) or a subscript word of four letters or
#: more (``K2_stabilizing``, ``xi_perturbation``) is an identifier, printed as text (as math the first
#: would be a double subscript); so is a plural in parentheses (``term(s)``).
_IDENT = r"[A-Za-z][A-Za-z0-9]*(?:_[A-Za-z0-9]+){2,}|[A-Za-z][A-Za-z0-9]*_[A-Za-z]{4,}\d*|[A-Za-z]+\(s\)"
_TOKEN = re.compile(r"(" + _IDENT + r"|\d+'s\b|\d+(?:\.\d+)?(?:[eE][-+]?\d+)?|[A-Za-z]+'s\b|[A-Za-z]+\d*|<=|>=|!=|=>|\S)"
                    r"|(\s+)")
_OPS = {"<=": r"\leq", ">=": r"\geq", "!=": r"\neq", "=>": r"\Rightarrow", "~": r"\sim", "*": r"\ast"}
_NEUTRAL = set("()[]'|.")
_OPEN, _CLOSE = "([", ")]"
_MATH_CHARS = set("=<>+-/^_")


def _kind(tok: str) -> str:
    """``"M"`` (math), ``"T"`` (text) or ``"N"`` (punctuation: takes the kind of its neighbours)."""
    if re.fullmatch(_IDENT, tok) or re.fullmatch(r"\d+'s", tok):
        return "T"
    if tok in _OPS or tok in _MATH_CHARS or re.fullmatch(r"\d+(?:\.\d+)?(?:[eE][-+]?\d+)?", tok):
        return "M"
    if tok in _GREEK or re.fullmatch(r"[A-Za-z]\d*|[A-Z]{2,3}\d*", tok):
        return "M"
    if tok in _NEUTRAL:
        return "N"
    return "T"


def _as_math(tok: str) -> str:
    if re.fullmatch(r"\d+(?:\.\d+)?[eE][-+]?\d+", tok):
        mant, exp = re.split(r"[eE]", tok)
        return f"{mant} \\times 10^{{{int(exp)}}}"
    if tok in _GREEK:
        return "\\" + tok
    if tok in _OPS:
        return _OPS[tok]
    if re.fullmatch(r"[A-Z]{2,3}\d*", tok):
        return tok
    if re.fullmatch(r"[A-Za-z]{2,}\d*", tok):
        return f"\\mathrm{{{tok}}}"
    return tok


def math_text(text: str) -> str:
    """Plain text of the library (statements, reasons) as LaTeX: words stay text (escaped); symbols,
    Greek names, numbers, comparisons and sub- and superscripts go into inline math."""
    parts = _TOKEN.findall(str(text))
    toks = [(tok, sp) for tok, sp in parts]
    kinds = []
    for tok, sp in toks:
        kinds.append("S" if sp else _kind(tok))
    # a subscript or superscript takes the next token into math; a word after '_' or '^' is math
    for i, (tok, _) in enumerate(toks):
        if tok in ("_", "^") and i + 1 < len(toks) and toks[i + 1][0]:
            kinds[i + 1] = "M"

    def neighbour(i: int, step: int) -> str:
        j = i + step
        while 0 <= j < len(kinds) and kinds[j] in ("S", "N"):
            j += step
        return kinds[j] if 0 <= j < len(kinds) else "T"

    resolved: list[str] = []
    opened: list[str] = []                       # kinds of the open brackets, innermost last
    for i, k in enumerate(kinds):
        tok = toks[i][0]
        if tok and tok in _CLOSE and opened:
            k = opened.pop()                       # a closing bracket goes with its opening one
        elif k in ("S", "N"):
            k = "M" if neighbour(i, -1) == "M" and neighbour(i, 1) == "M" else ("S" if k == "S" else "T")
            if tok and tok in _OPEN and neighbour(i, 1) == "M" and (i == 0 or toks[i - 1][0]):
                k = "M" if neighbour(i, -1) == "M" else k
        if tok and tok in _OPEN:
            opened.append(k)
        resolved.append(k)
    out: list[str] = []
    i = 0
    while i < len(toks):
        if resolved[i] == "M":
            j = i
            while j < len(toks) and resolved[j] in ("M", "S") and not (
                    resolved[j] == "S" and (j + 1 >= len(toks) or resolved[j + 1] != "M")):
                j += 1
            pieces, k = [], i
            while k < j:
                tok, sp = toks[k]
                if sp:
                    pieces.append(" ")
                elif tok in ("_", "^") and k + 1 < j and toks[k + 1][0] == "(":
                    depth, m = 0, k + 1            # rho^(kappa+1): the group, without its parentheses
                    while m < j:
                        depth += {"(": 1, ")": -1}.get(toks[m][0], 0)
                        if depth == 0:
                            break
                        m += 1
                    inner = "".join(" " if sp else _as_math(t) for t, sp in toks[k + 2:m])
                    pieces.append(f"{tok}{{{inner}}}")
                    k = m
                elif tok in ("_", "^") and k + 1 < j and toks[k + 1][0]:
                    pieces.append(f"{tok}{{{_as_math(toks[k + 1][0])}}}")
                    k += 1
                else:
                    pieces.append(_as_math(tok))
                k += 1
            body = "".join(pieces)
            if body.startswith(" ") and out and not out[-1].endswith(" "):
                out.append(" ")
            out.append("$" + body.strip() + "$")
            i = j
        else:
            tok, sp = toks[i]
            out.append(" " if sp else escape(tok))
            i += 1
    return "".join(out).strip()


def booktabs_table(header: Sequence[str], rows: Iterable[Sequence[str]], *, align: str | None = None,
                   math: bool = True, header_math: bool = False) -> str:
    """A ``tabular`` with booktabs rules; cells become :func:`math_text` (``math=True``) or escaped
    text.  Header cells are escaped text, or already LaTeX with ``header_math=True``."""
    rows = [list(r) for r in rows]
    align = align or "l" * len(header)
    fmt = math_text if math else escape
    lines = [f"\\begin{{tabular}}{{{align}}}", r"\toprule", " & ".join(h if header_math else escape(h) for h in header) + r" \\",
             r"\midrule"]
    for r in rows:
        lines.append(" & ".join(_cell(c, fmt) for c in r) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines)


def _cell(c: str, fmt) -> str:
    c = str(c)
    if c in ("---", "-", "\u2014", ""):                    # an empty cell
        return "---" if c else ""
    if re.fullmatch(r"[A-Za-z][A-Za-z0-9]*(?:_[A-Za-z0-9]+){2,}", c):   # an identifier, not a subscript
        return escape(c)
    if re.fullmatch(r"[A-Za-z]+", c) and c not in _GREEK:          # a plain word stays text
        return c
    if re.fullmatch(r"[\d.]+%", c):
        return escape(c)
    return fmt(c)
