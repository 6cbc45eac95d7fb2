"""Writes the nesting-limit cases under invalid/ (run once; the files are committed).

The parser accepts at most 256 levels of nesting (rewardc_syntax::MAX_NESTING)
and 1024 `if`s per declaration (rewardc_syntax::MAX_IFS_PER_DECLARATION).
"""

from pathlib import Path

HERE = Path(__file__).resolve().parent.parent / "invalid"
N = 300

cases = {
    # 300 nested parentheses.
    "too_deep": "reward too_deep\nterm t = " + "(" * N + "1" + ")" * N + "\n",
    # 300 nested `if`s in the else arm.
    "too_deep_if": "reward too_deep_if\ninput c: bool\nterm t = " + "if c then 0 else " * N + "1\n",
    # A left-associative chain of 300 additions: the tree is 300 deep.
    "too_deep_chain": "reward too_deep_chain\ninput x: scalar\nterm t = x" + " + x" * N + "\n",
    # 300 unary minus signs.
    "too_deep_negation": "reward too_deep_negation\ninput x: scalar\nterm t = " + "- " * N + "x\n",
    # More `if`s in one declaration than the parser reads (1024); `success`
    # inside the expression does not start a new declaration.
    "too_many_ifs": "reward too_many_ifs\nterm t = " + "if success then " * 1100 + "1\n",
}

for name, text in cases.items():
    (HERE / f"{name}.reward").write_text(text)
