/**
 * @file The tree-sitter grammar of `.reward` files, the language of rewardc.
 * @license MIT OR Apache-2.0
 *
 * It follows the compiler's grammar, crates/rewardc-syntax/src/reward.pest,
 * rule for rule: a `reward NAME` header, then declarations that each start
 * with a keyword; expressions in the same levels, loosest first (`if`, `or`,
 * `and`, `not`, comparisons, `+ -`, `* /`, unary `-`, `^`, postfix `.x`,
 * `[i]`, `[a:b]`); keywords reserved wherever pest reads `ident` (names in
 * expressions, the header's name, callees, types, sources). A declared name
 * may be any word, keywords included, as pest's `name` accepts: the checker
 * rejects a keyword there with its own error (E0012). The parser's limits
 * (E0015 nesting depth, E0024 `if`s per declaration) are not grammar and are
 * not expressed here. `state`, `machine`, `stage`, `init`, `when` and `pays`
 * are keywords only where pest reads them (not reserved: a name may be
 * spelled so); `next` is reserved. A member `NAME.MEMBER` (a machine's
 * stage) follows a name or `next.NAME` only, as in pest; the checker
 * reports `v.w` on a vector (E0001).
 *
 * editors/tests/test_tree_sitter.py keeps the keywords and the highlight
 * lists in step with the pest grammar and the compiler's registries.
 */

/// The reserved words: pest's `keyword` rule.
const KEYWORDS = [
  'reward', 'input', 'param', 'let', 'success', 'term', 'shaping', 'in', 'from',
  'if', 'then', 'else', 'and', 'or', 'not', 'true', 'false', 'next',
];

/**
 * A left-associative binary level: `level (op operand)*`.
 * @param {RuleOrLiteral} level the rule being defined (for left recursion)
 * @param {RuleOrLiteral} operator
 * @param {RuleOrLiteral} operand the next tighter level
 * @returns {SeqRule}
 */
function leftBinary(level, operator, operand) {
  return seq(field('left', level), field('operator', operator), field('right', operand));
}

module.exports = grammar({
  name: 'reward',

  extras: $ => [/\s/, $.comment],

  word: $ => $.identifier,

  reserved: {
    global: _ => KEYWORDS,
    // pest's `name`: a declared name may be spelled like a keyword (E0012 is the checker's).
    declared_name: _ => [],
  },

  // `m.` then a stage or `v.` then an axis: decided by the token after the dot.
  conflicts: $ => [[$._primary, $.member_expression]],

  rules: {
    source_file: $ => seq($.header, repeat($._declaration)),

    /// `reward NAME`
    header: $ => seq('reward', field('name', $.identifier)),

    _declaration: $ => choice(
      $.input_declaration,
      $.param_declaration,
      $.let_declaration,
      $.success_declaration,
      $.term_declaration,
      $.shaping_declaration,
      $.state_declaration,
      $.machine_declaration,
    ),

    _declared_name: $ => reserved('declared_name', $.identifier),

    /// `input NAME: TYPE [in LO .. HI] [from SOURCE]`
    input_declaration: $ => seq(
      'input',
      field('name', $._declared_name),
      ':',
      field('type', $.type),
      optional(field('range', $.range_clause)),
      optional(field('from', $.from_clause)),
      optional(field('init', $.init_clause)),
    ),

    /// `init EXPR`: a `prev.action` input's value before an episode's first step.
    init_clause: $ => seq('init', field('value', $._expression)),

    /// `scalar`, `bool`, `vec3`, `vecN` or `vec[N]`: any name (the checker knows the types).
    type: $ => seq(
      field('name', $.identifier),
      optional(seq('[', field('width', $.integer), ']')),
    ),

    range_clause: $ => seq('in', field('low', $._expression), '..', field('high', $._expression)),

    from_clause: $ => seq('from', field('source', $.source)),

    /// `achieved_goal`, `desired_goal`, `observation[A:B]`, `action[A:B]`,
    /// `info.NAME`, each optionally after `prev.`. `prev` is not reserved:
    /// a source written `prev` alone parses (the checker rejects it).
    source: $ => choice(
      seq(field('prev', $.prev), '.', $._source_after_prev),
      $._source_after_prev,
      seq(field('kind', alias($.prev, $.identifier)), optional(field('slice', $.slice))),
    ),
    _source_after_prev: $ => seq(
      field('kind', $.identifier),
      optional(choice(seq('.', field('field', $.identifier)), field('slice', $.slice))),
    ),

    prev: _ => 'prev',

    /// `[A:B]`, half-open, integer literals.
    slice: $ => seq('[', field('start', $.integer), ':', field('end', $.integer), ']'),

    /// `param NAME = EXPR`
    param_declaration: $ => seq('param', field('name', $._declared_name), '=', field('value', $._expression)),
    /// `let NAME = EXPR`
    let_declaration: $ => seq('let', field('name', $._declared_name), '=', field('value', $._expression)),
    /// `success EXPR`
    success_declaration: $ => seq('success', field('condition', $._expression)),
    /// `term NAME = EXPR`
    term_declaration: $ => seq('term', field('name', $._declared_name), '=', field('value', $._expression)),
    /// `shaping NAME = PHI`
    shaping_declaration: $ => seq('shaping', field('name', $._declared_name), '=', field('value', $._expression)),
    /// `state NAME: TYPE init EXPR next EXPR`
    state_declaration: $ => seq(
      'state', field('name', $._declared_name), ':', field('type', $.type),
      'init', field('init', $._expression),
      'next', field('next', $._expression),
    ),
    /// `machine NAME { stage ... edge ... }`
    machine_declaration: $ => seq(
      'machine', field('name', $._declared_name),
      '{', repeat(choice($.stage_declaration, $.edge_declaration)), '}',
    ),
    /// `stage NAME [pays EXPR]`
    stage_declaration: $ => seq('stage', field('name', $._declared_name), optional($.pays_clause)),
    /// `FROM -> TO when GUARD [pays EXPR]`
    edge_declaration: $ => seq(
      field('from', $._declared_name), '->', field('to', $._declared_name),
      'when', field('guard', $._expression), optional($.pays_clause),
    ),
    pays_clause: $ => seq('pays', field('value', $._expression)),

    // An expression: an `if` is one only where a whole expression stands
    // (not as an operand: `1 + if c then 1 else 0` is a syntax error).
    _expression: $ => choice($.if_expression, $._disjunction),

    /// `if c then a else b`; each arm extends as far right as it can.
    if_expression: $ => seq(
      'if', field('condition', $._expression),
      'then', field('consequence', $._expression),
      'else', field('alternative', $._expression),
    ),

    _disjunction: $ => choice(alias($._or, $.binary_expression), $._conjunction),
    _or: $ => leftBinary($._disjunction, 'or', $._conjunction),

    _conjunction: $ => choice(alias($._and, $.binary_expression), $._negation),
    _and: $ => leftBinary($._conjunction, 'and', $._negation),

    // `not` may repeat and starts an operand of `and`/`or` only.
    _negation: $ => choice(alias($._not, $.unary_expression), $._comparison),
    _not: $ => seq(field('operator', 'not'), field('operand', $._negation)),

    // Comparisons do not chain: both sides are sums.
    _comparison: $ => choice(alias($._compare, $.binary_expression), $._sum),
    _compare: $ => seq(
      field('left', $._sum),
      field('operator', choice('<=', '>=', '==', '!=', '<', '>')),
      field('right', $._sum),
    ),

    _sum: $ => choice(alias($._add, $.binary_expression), $._product),
    _add: $ => leftBinary($._sum, choice('+', '-'), $._product),

    _product: $ => choice(alias($._multiply, $.binary_expression), $._negative),
    _multiply: $ => leftBinary($._product, choice('*', '/'), $._negative),

    // Unary minus binds looser than `^`: `-x ^ 2` is `-(x ^ 2)`.
    _negative: $ => choice(alias($._negate, $.unary_expression), $._power),
    _negate: $ => seq(field('operator', '-'), field('operand', $._negative)),

    // `^` is right associative and its right operand may be negated: `a ^ -b ^ c` is `a ^ (-(b ^ c))`.
    _power: $ => choice(alias($._raise, $.binary_expression), $._postfix),
    _raise: $ => seq(field('left', $._postfix), field('operator', '^'), field('right', $._exponent)),
    _exponent: $ => choice(alias($._negate_exponent, $.unary_expression), $._power),
    _negate_exponent: $ => seq(field('operator', '-'), field('operand', $._exponent)),

    _postfix: $ => choice(
      $.member_expression,
      $.component_expression,
      $.index_expression,
      $.slice_expression,
      $._primary,
    ),

    /// `e.x`, `e.y`, `e.z`
    component_expression: $ => seq(field('value', $._postfix), '.', field('axis', $.axis)),

    /// `m.STAGE` (a machine's stage) or `next.m.STAGE`: after a name only, as in pest.
    member_expression: $ => seq(
      field('value', choice($.identifier, $.next_expression)), '.', field('member', $.identifier),
    ),
    axis: _ => choice('x', 'y', 'z'),

    /// `e[i]`
    index_expression: $ => seq(field('value', $._postfix), '[', field('index', $.integer), ']'),
    /// `e[a:b]`
    slice_expression: $ => seq(
      field('value', $._postfix),
      '[', field('start', $.integer), ':', field('end', $.integer), ']',
    ),

    _primary: $ => choice(
      $.call_expression,
      $.number,
      $.true,
      $.false,
      $.success_value,
      $.next_expression,
      $.identifier,
      $.parenthesized_expression,
    ),

    /// `next.NAME`: a state's value after the step (`next.m.STAGE` is a member of it).
    next_expression: $ => seq('next', '.', field('name', $.identifier)),

    /// `f(a, ...)`: only built-ins can be called (the checker knows them).
    call_expression: $ => seq(field('function', $.identifier), field('arguments', $.arguments)),
    arguments: $ => seq('(', optional(seq($._expression, repeat(seq(',', $._expression)))), ')'),

    parenthesized_expression: $ => seq('(', $._expression, ')'),

    true: _ => 'true',
    false: _ => 'false',
    /// `success` read in an expression: the value of the success predicate.
    success_value: _ => 'success',

    number: _ => /[0-9]+(\.[0-9]+)?([eE][+-]?[0-9]+)?/,
    integer: _ => /[0-9]+/,

    identifier: _ => /[A-Za-z_][A-Za-z0-9_]*/,

    comment: _ => token(seq('#', /[^\n]*/)),
  },
});
