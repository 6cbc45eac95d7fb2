"""A Pygments lexer for ``.reward`` files.

Registered as the ``pygments.lexers`` entry point ``reward`` (files
``*.reward``), so Sphinx, MkDocs (``pymdownx.highlight``), Jupyter and
``pygmentize`` highlight rewards once the package is installed::

    pygmentize -l reward rewards/paper/axes_priority.reward

This module imports nothing from the compiler (only Pygments): its word lists
are written out here and python/tests/test_lexer.py keeps them equal to the
sources of truth, the pest grammar's keywords (crates/rewardc-syntax), the
built-in registry (crates/rewardc-check/src/builtins.rs), the sources of a
``from`` clause, ``tolerance``'s sigmoid names and the predeclared constants.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

from pygments.lexer import RegexLexer, bygroups, words
from pygments.token import (
    Comment,
    Keyword,
    Name,
    Number,
    Operator,
    Punctuation,
    Whitespace,
)

__all__ = ["RewardLexer"]

# Pygments' stubs leave `bygroups` untyped; called through this name it is typed.
_groups: Callable[..., Any] = bygroups

#: The grammar's reserved words (`keyword` in reward.pest).
KEYWORDS = (
    "reward",
    "input",
    "param",
    "let",
    "success",
    "term",
    "shaping",
    "in",
    "from",
    "if",
    "then",
    "else",
    "and",
    "or",
    "not",
    "true",
    "false",
    "next",
)
#: The words that start a declaration.
DECLARATIONS = ("input", "param", "let", "term", "shaping")
#: The declarations whose keyword is not reserved (a name may be spelled so): keywords at a line's start.
LINE_DECLARATIONS = ("state", "machine", "stage")
#: The other words that are keywords only where they stand (`init`, `when`, `pays` after an operand).
CONTEXTUAL = ("init", "when", "pays")
#: The types an input may declare besides ``vecN`` and ``vec[N]``.
TYPES = ("scalar", "bool")
#: Where an input is read from (`from SOURCE`, optionally after ``prev.``).
SOURCES = ("achieved_goal", "desired_goal", "observation", "action", "info", "episode")
#: MuJoCo state read by name or address (`from qpos.NAME`, `from sensor[A:B]`).
MUJOCO_SOURCES = (
    "qpos",
    "qvel",
    "ctrl",
    "sensor",
    "xpos",
    "xquat",
    "xmat",
    "xipos",
    "subtree_com",
    "site_xpos",
    "site_xmat",
    "geom_xpos",
    "geom_xmat",
)
#: The built-in functions of the registry; ``vecN(...)`` (``vec3``, ``vec78``) is matched by pattern.
BUILTINS = (
    "abs",
    "sqrt",
    "exp",
    "log",
    "tanh",
    "step",
    "min",
    "max",
    "clamp",
    "sin",
    "cos",
    "tan",
    "asin",
    "acos",
    "atan",
    "atan2",
    "sinh",
    "cosh",
    "wrap_angle",
    "norm",
    "norm1",
    "dist",
    "dist1",
    "dot",
    "sum",
    "mean",
    "norm_inf",
    "finite",
    "vec",
    "quat_mul",
    "quat_conj",
    "quat_rotate",
    "quat_angle",
    "tolerance",
    "norm_quadratic",
    "norm_l22",
    "norm_l2",
    "norm_cosh",
    "norm_power",
    "norm_smooth_abs",
    "norm_smooth_abs2",
    "norm_rectify",
)
#: ``tolerance``'s sigmoid names (dm_control's).
SIGMOIDS = ("gaussian", "hyperbolic", "long_tail", "reciprocal", "cosine", "linear", "quadratic", "tanh_squared")
#: The constants declared before a file's first line.
CONSTANTS = ("pi", "inf")

_IDENT = r"[A-Za-z_][A-Za-z0-9_]*"


class RewardLexer(RegexLexer):
    """The ``.reward`` language: declarations, types, sources, built-ins, numbers and comments."""

    name = "Reward"
    aliases = ("reward",)
    filenames = ("*.reward",)
    mimetypes = ("text/x-reward",)

    tokens: ClassVar[dict[str, list[Any]]] = {
        "root": [
            (r"\n", Whitespace),
            # `success` opens a declaration at the start of a line; elsewhere it is the success value.
            (r"^([ \t]*)(success)\b", _groups(Whitespace, Keyword.Declaration)),
            # `state`, `machine` and `stage` open one at a line's start only: elsewhere they are names.
            (
                rf"^([ \t]*)({'|'.join(LINE_DECLARATIONS)})\b(\s+)({_IDENT})",
                _groups(Whitespace, Keyword.Declaration, Whitespace, Name.Variable),
            ),
            (r"[ \t\r]+", Whitespace),
            (r"#.*$", Comment.Single),
            (rf"\b(reward)(\s+)({_IDENT})", _groups(Keyword.Declaration, Whitespace, Name.Class)),
            (
                rf"\b({'|'.join(DECLARATIONS)})\b(\s+)({_IDENT})",
                _groups(Keyword.Declaration, Whitespace, Name.Variable),
            ),
            # After an operand and one space: `init`, `when`, `pays` (elsewhere they are names).
            (rf"(?<=[\w\])][ \t])({'|'.join(CONTEXTUAL)})\b", Keyword),
            (
                rf"(:)(\s*)(\b(?:{'|'.join(TYPES)}|vec\d+|vec(?=\s*\[)))\b",
                _groups(Punctuation, Whitespace, Keyword.Type),
            ),
            (
                rf"\b(from)(\s+)(?:(prev)(\s*)(\.)(\s*))?({'|'.join(SOURCES + MUJOCO_SOURCES)})\b",
                _groups(
                    Keyword, Whitespace, Name.Builtin.Pseudo, Whitespace, Punctuation, Whitespace, Name.Builtin.Pseudo
                ),
            ),
            (words(("if", "then", "else"), suffix=r"\b"), Keyword),
            (words(("and", "or", "not"), suffix=r"\b"), Operator.Word),
            (words(("in", "from", "next"), suffix=r"\b"), Keyword),
            (words(("true", "false"), suffix=r"\b"), Keyword.Constant),
            (r"\bsuccess\b", Name.Builtin.Pseudo),
            (words(CONSTANTS, prefix=r"\b", suffix=r"\b"), Name.Constant),
            (words(SIGMOIDS, prefix=r"\b", suffix=r"\b"), Name.Constant),
            # Only a call is the built-in: a `let` may share a built-in's name.
            (words(BUILTINS, prefix=r"\b", suffix=r"(?=\s*\()"), Name.Builtin),
            (r"\bvec\d+(?=\s*\()", Name.Builtin),
            (rf"\b{_IDENT}(?=\s*\()", Name.Function),
            (r"\d+\.\d+([eE][+-]?\d+)?|\d+[eE][+-]?\d+", Number.Float),
            (r"\d+", Number.Integer),
            (rf"(?<=\.){_IDENT}", Name.Attribute),
            (r"\.\.", Operator),
            (r"->", Operator),
            (r"<=|>=|==|!=|<|>", Operator),
            (r"[-+*/^=]", Operator),
            (r"[.,:()\[\]{}]", Punctuation),
            (rf"\b(?:{'|'.join(TYPES)}|vec\d+)\b", Keyword.Type),
            (words(SOURCES, prefix=r"\b", suffix=r"\b"), Name.Builtin.Pseudo),
            (_IDENT, Name),
        ],
    }
