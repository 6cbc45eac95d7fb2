; Highlights for `.reward` files.
;
; The patterns do not overlap (where two could match one node, a `not-match?`
; predicate excludes the other's names), so editors that let the first match win (Helix) and
; those that let the last win (Neovim) colour alike. The lists of keywords,
; types, built-ins, sigmoids and sources are checked against the compiler by
; editors/tests/test_tree_sitter.py.

; Keywords

[
  "reward"
  "input"
  "param"
  "let"
  "term"
  "shaping"
  "in"
  "from"
  "state"
  "init"
  "next"
  "machine"
  "stage"
  "when"
  "pays"
] @keyword

[
  "if"
  "then"
  "else"
] @keyword.conditional

[
  "and"
  "or"
  "not"
] @keyword.operator

[
  (true)
  (false)
] @boolean

(success_declaration
  "success" @keyword)

; `success` in an expression: the value of the success predicate.
(success_value) @constant.builtin

; Names

(header
  name: (identifier) @type)

(input_declaration
  name: (identifier) @variable)

(let_declaration
  name: (identifier) @variable)

(term_declaration
  name: (identifier) @variable)

(shaping_declaration
  name: (identifier) @variable)

(state_declaration
  name: (identifier) @variable)

(machine_declaration
  name: (identifier) @variable)

; A machine's stages.

(stage_declaration
  name: (identifier) @constant)

(edge_declaration
  from: (identifier) @constant
  to: (identifier) @constant)

(member_expression
  member: (identifier) @property)

(param_declaration
  name: (identifier) @constant)

; The constants declared before a file's first line.
((identifier) @constant.builtin
  (#any-of? @constant.builtin "pi" "inf"))

; Types

(type
  name: (identifier) @type.builtin
  (#any-of? @type.builtin "scalar" "bool"))

(type
  name: (identifier) @type.builtin
  (#match? @type.builtin "^vec([1-9][0-9]*)?$"))

; Any other name is a type the checker does not know.
(type
  name: (identifier) @type
  (#not-match? @type "^(scalar|bool|vec([1-9][0-9]*)?)$"))

; Sources

(source
  prev: (prev) @variable.builtin)

; Every word in a source's place names one (the checker rejects unknown ones),
; so new kinds of source need no change here.
(source
  kind: (identifier) @variable.builtin)

(source
  field: (identifier) @property)

; Built-in functions

(call_expression
  function: (identifier) @function.builtin
  (#any-of? @function.builtin
    "abs" "sqrt" "exp" "log" "tanh" "step" "min" "max" "clamp" "sin" "cos" "tan" "asin" "acos"
    "atan" "atan2" "sinh" "cosh" "wrap_angle" "norm" "norm1" "dist" "dist1" "dot" "sum" "mean"
    "norm_inf" "finite" "vec" "quat_mul" "quat_conj" "quat_rotate" "quat_angle" "tolerance"
    "norm_quadratic" "norm_l22" "norm_l2" "norm_cosh" "norm_power" "norm_smooth_abs"
    "norm_smooth_abs2" "norm_rectify"))

; `vecN(...)`: the vector of N components (`vec3`, `vec78`).
(call_expression
  function: (identifier) @function.builtin
  (#match? @function.builtin "^vec[1-9][0-9]*$"))

; `tolerance`'s sigmoid names: bare words, not names in scope.
(call_expression
  function: (identifier) @_tolerance
  arguments: (arguments
    (identifier) @constant.builtin
    (#any-of? @constant.builtin
      "gaussian" "hyperbolic" "long_tail" "reciprocal" "cosine" "linear" "quadratic"
      "tanh_squared"))
  (#eq? @_tolerance "tolerance"))

; Expressions

(component_expression
  axis: (axis) @property)

[
  (number)
  (integer)
] @number

[
  "+"
  "-"
  "*"
  "/"
  "^"
  "<"
  "<="
  ">"
  ">="
  "=="
  "!="
  "="
  ".."
  "->"
] @operator

[
  "("
  ")"
  "["
  "]"
  "{"
  "}"
] @punctuation.bracket

[
  ","
  ":"
  "."
] @punctuation.delimiter

(comment) @comment
