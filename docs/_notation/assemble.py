"""Assemble docs/notation.md from the fragments in this folder: ``python docs/_notation/assemble.py``."""
from pathlib import Path

HERE = Path(__file__).parent
ORDER = ["00_foundation", "lqr", "certify", "sparse", "sdp", "walks", "decay", "bounds", "algorithm", "verify", "proofs"]
TITLES = {"lqr": "Exact LQR layer: solvers and conventions", "certify": "Certified numbers (`netlqr_theory.certify`)",
          "decay": "SED and the Exponential Decay Property", "proofs": "proofs_check"}
HEADER = """# Notation: paper symbol to code

The one dictionary from the paper's symbols (Yan & Shen, arXiv:2403.03055) to the library's names,
with the conventions stated once. Sections follow the paper's concepts. The rows are kept next to
the code that defines them (`docs/_notation/*.md`) and assembled here by `python docs/_notation/assemble.py`.

Conventions used everywhere:

- Lyapunov equations: `P_K = Q + K^T R K + (A - BK)^T P_K (A - BK)` (transpose on the left),
  `Xi_K = Psi + (A - BK) Xi_K (A - BK)^T` (transpose on the right).
- Eigenvalues in increasing order: `sigma_1` is the smallest, `sigma_n` the largest (the paper's notation
  section); where a formula reads more naturally with the other order, both readings are computed.
- `M^kappa` in the "if" reading (a subspace); the literal "iff" reading is a finding of `proofs_check`.
- Norms: `||.||` the spectral norm of a matrix (Euclidean for vectors), `||.||_F` Frobenius; block norms
  `||[X]_ij||` spectral.
- Verdicts: holds / violated / vacuous / inconclusive; three-valued comparisons True / False / None.
"""


def main() -> None:
    parts = [HEADER]
    for name in ORDER:
        p = HERE / f"{name}.md"
        if not p.exists():
            continue
        text = p.read_text().strip()
        if not text.startswith("#"):
            text = f"## {TITLES.get(name, name)}\n\n" + text
        parts.append(text + "\n")
    (HERE.parent / "notation.md").write_text("\n".join(parts))


if __name__ == "__main__":
    main()
