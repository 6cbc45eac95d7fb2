; A declaration the formatter breaks over lines (longer than 100 characters)
; folds to its first line, and so does a call with one argument per line.

[
  (input_declaration)
  (param_declaration)
  (let_declaration)
  (success_declaration)
  (term_declaration)
  (shaping_declaration)
  (arguments)
] @fold
