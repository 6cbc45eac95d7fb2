; Names and where they are used. A file is one scope: inputs, params, lets
; and terms share one namespace, declared before use, and nothing shadows.

(source_file) @local.scope

(input_declaration
  name: (identifier) @local.definition.var)

(param_declaration
  name: (identifier) @local.definition.constant)

(let_declaration
  name: (identifier) @local.definition.var)

(term_declaration
  name: (identifier) @local.definition.var)

(shaping_declaration
  name: (identifier) @local.definition.var)

; A name read as a value: an operand, an argument, a declaration's value.
; Not a callee (only built-ins are called, and a declared name does not hide
; one), a type, a source or the header's name.
(binary_expression
  (identifier) @local.reference)

(unary_expression
  (identifier) @local.reference)

(if_expression
  (identifier) @local.reference)

(parenthesized_expression
  (identifier) @local.reference)

(arguments
  (identifier) @local.reference)

(component_expression
  value: (identifier) @local.reference)

(index_expression
  value: (identifier) @local.reference)

(slice_expression
  value: (identifier) @local.reference)

(range_clause
  (identifier) @local.reference)

(param_declaration
  value: (identifier) @local.reference)

(let_declaration
  value: (identifier) @local.reference)

(term_declaration
  value: (identifier) @local.reference)

(shaping_declaration
  value: (identifier) @local.reference)

(success_declaration
  condition: (identifier) @local.reference)
