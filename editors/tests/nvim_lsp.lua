-- Neovim as the client of `rewardc lsp`, headless: what a user sees.
--
--   REWARDC_ROOT=$PWD REWARDC=target/release/rewardc nvim --headless -u NONE -i NONE -n \
--       -c "luafile editors/tests/nvim_lsp.lua"
--
-- Loads the plugin of editors/nvim (filetype detection, `require("rewardc").setup()`),
-- opens a file with errors and one with lints, and checks the diagnostics
-- (codes and ranges, against `rewardc check --format json`), hover on an
-- input and on a built-in (the text of the floating window), go to
-- definition (where the cursor lands), references (the quickfix list),
-- rename and formatting (the buffer's text afterwards), the completion menu
-- after `tol`, and that an edit that makes an error and one that fixes it
-- update the diagnostics. Every check prints `ok` or `FAIL`; the exit
-- status is the number of failures (0 when all pass).

local root = assert(os.getenv("REWARDC_ROOT"), "REWARDC_ROOT is the repository")
local rewardc_bin = os.getenv("REWARDC") or (root .. "/target/release/rewardc")
if rewardc_bin:sub(1, 1) ~= "/" then
  rewardc_bin = root .. "/" .. rewardc_bin
end
local TIMEOUT = 20000

local function say(line)
  io.stdout:write(line .. "\n")
end

local failures = 0
local function check(name, ok, detail)
  if ok then
    say("ok   " .. name)
  else
    failures = failures + 1
    say("FAIL " .. name .. (detail and (" | " .. vim.inspect(detail):gsub("\n%s*", " ")) or ""))
  end
  return ok
end

-- Any error in the script itself is a failure, not a hang.
local function run(body)
  local ok, err = xpcall(body, debug.traceback)
  if not ok then
    failures = failures + 1
    say("FAIL the script stopped: " .. tostring(err))
  end
  for _, client in ipairs(vim.lsp.get_active_clients()) do
    client.stop()
  end
  vim.wait(2000, function()
    return #vim.lsp.get_active_clients() == 0
  end, 50)
  say(string.format("%d failed", failures))
  io.stdout:flush()
  os.exit(failures)
end

local function copy_to_tmp(relative, dir)
  local text = table.concat(vim.fn.readfile(root .. "/" .. relative), "\n") .. "\n"
  local path = dir .. "/" .. vim.fn.fnamemodify(relative, ":t")
  vim.fn.writefile(vim.split(text, "\n", true), path, "b")
  return path, text
end

local function buffer_text(bufnr)
  return table.concat(vim.api.nvim_buf_get_lines(bufnr, 0, -1, false), "\n")
end

local function wait_for(what, predicate)
  local ok = vim.wait(TIMEOUT, predicate, 20)
  if not ok then
    say("     (timed out waiting for " .. what .. ")")
  end
  return ok
end

local function diagnostics_of(bufnr)
  local found = vim.diagnostic.get(bufnr)
  table.sort(found, function(a, b)
    if a.lnum ~= b.lnum then
      return a.lnum < b.lnum
    end
    return a.col < b.col
  end)
  return found
end

-- What `rewardc check --format json` reports for a file: {code, line, column} (1-based), sorted.
local function check_json(path)
  local out = vim.fn.system({ rewardc_bin, "check", "--format", "json", path })
  local found = {}
  for _, d in ipairs(vim.fn.json_decode(out)) do
    table.insert(found, { d.code, d.line, d.column, d.end_line, d.end_column })
  end
  table.sort(found, function(a, b)
    if a[2] ~= b[2] then
      return a[2] < b[2]
    end
    return a[3] < b[3]
  end)
  return found
end

local function as_check_json(diags)
  local out = {}
  for _, d in ipairs(diags) do
    table.insert(out, { d.code, d.lnum + 1, d.col + 1, d.end_lnum + 1, d.end_col + 1 })
  end
  return out
end

-- The lines of the floating window `action` opens (hover), then closes it.
local function floating_text(action)
  local before = {}
  for _, w in ipairs(vim.api.nvim_list_wins()) do
    before[w] = true
  end
  action()
  local float
  wait_for("a floating window", function()
    for _, w in ipairs(vim.api.nvim_list_wins()) do
      if not before[w] and vim.api.nvim_win_get_config(w).relative ~= "" then
        float = w
        return true
      end
    end
    return false
  end)
  if float == nil then
    return ""
  end
  local text = table.concat(vim.api.nvim_buf_get_lines(vim.api.nvim_win_get_buf(float), 0, -1, false), "\n")
  vim.api.nvim_win_close(float, true)
  return text
end

local function hover_at(line, col)
  vim.api.nvim_win_set_cursor(0, { line, col })
  return floating_text(vim.lsp.buf.hover)
end

local function contains(text, piece)
  return text:find(piece, 1, true) ~= nil
end

run(function()
  local dir = vim.fn.tempname()
  vim.fn.mkdir(dir, "p")
  vim.opt.runtimepath:prepend(root .. "/editors/nvim")
  -- The parser, built for this Neovim's tree-sitter (`make nvim-parser`), in `parser/reward.so` there.
  local parser = os.getenv("NVIM_PARSER") or (root .. "/target/tree-sitter/nvim/parser/reward.so")
  vim.opt.runtimepath:append(vim.fn.fnamemodify(parser, ":h:h"))
  vim.cmd("filetype on")
  require("rewardc").setup({ cmd = { rewardc_bin, "lsp" } })

  ---------------------------------------------------------------- errors
  local errors_path = copy_to_tmp("tests/ui/invalid/multiple_errors.reward", dir)
  vim.cmd("edit " .. vim.fn.fnameescape(errors_path))
  local errors_buf = vim.api.nvim_get_current_buf()
  check("filetype of a .reward file", vim.bo.filetype == "reward", vim.bo.filetype)
  check("a client attached", wait_for("the client", function()
    return #vim.lsp.buf_get_clients(errors_buf) == 1
  end))
  wait_for("diagnostics", function()
    return #vim.diagnostic.get(errors_buf) >= 6
  end)
  local diags = diagnostics_of(errors_buf)
  local expected = check_json(errors_path)
  check("six errors, as `rewardc check` reports them (codes and ranges)",
    #expected == 6 and vim.deep_equal(as_check_json(diags), expected),
    { got = as_check_json(diags), want = expected })
  local unknown
  for _, d in ipairs(diags) do
    if d.code == "E0003" then
      unknown = d
    end
  end
  check("E0003 `gaol` is an error under `gaol` (line 6, columns 24-27)",
    unknown ~= nil and unknown.severity == vim.diagnostic.severity.ERROR
      and unknown.lnum == 5 and unknown.col == 23 and unknown.end_lnum == 5 and unknown.end_col == 27
      and contains(unknown.message, "`gaol`") and unknown.source == "rewardc",
    unknown)

  -- Hover on a built-in in the file with errors: `dist` in `let d = dist(achieved, gaol)`.
  local text = hover_at(6, 9)
  check("hover on the built-in `dist` shows its signature and doc line",
    contains(text, "dist(a, b)") and contains(text, "norm(a - b)"), text)
  -- Hover on an input in the file with errors: `achieved` on line 2.
  text = hover_at(2, 7)
  check("hover on the input `achieved` (file with errors) shows its declaration and source",
    contains(text, "input `achieved`") and contains(text, "achieved_goal"), text)
  -- A correct `let` in a file with one error: its type and computed range.
  -- (Pending: the server answers this only once a file checks; the work on
  -- hover in files with errors, issue 20, makes it pass.)
  vim.api.nvim_buf_set_lines(errors_buf, 0, -1, false, {
    "reward one_error",
    "input achieved: vec3 in vec3(0, 0, 0) .. vec3(1, 1, 1) from achieved_goal",
    "input goal: vec3 in vec3(0, 0, 0) .. vec3(1, 1, 1) from desired_goal",
    "let gap = vec4(achieved, 1)",
    "let d = dist(achieved, gaol)",
    "term t = -sum(gap)",
  })
  wait_for("the one error", function()
    local ds = vim.diagnostic.get(errors_buf)
    return #ds == 1 and ds[1].code == "E0003"
  end)
  text = hover_at(4, 5)
  check("hover on the let `gap` (file with an error) shows its type and computed range",
    contains(text, "`vec4` (width 4)") and contains(text, "computed range"), text)

  ---------------------------------------------------------------- lints
  local lints_path, lints_text = copy_to_tmp("rewards/paper/axes_priority.reward", dir)
  -- Unformatted on purpose: `dist(achieved,goal)` and a long line.
  local unformatted = lints_text:gsub("dist%(achieved, goal%)", "dist(achieved,goal)")
  vim.fn.writefile(vim.split(unformatted, "\n", true), lints_path, "b")
  vim.cmd("edit " .. vim.fn.fnameescape(lints_path))
  local buf = vim.api.nvim_get_current_buf()
  wait_for("lints", function()
    return #vim.diagnostic.get(buf) > 0
  end)
  diags = diagnostics_of(buf)
  expected = check_json(lints_path)
  check("the lints of `rewardc check` (codes and ranges)",
    #expected > 0 and vim.deep_equal(as_check_json(diags), expected),
    { got = as_check_json(diags), want = expected })
  local w0001
  for _, d in ipairs(diags) do
    if d.code == "W0001" then
      w0001 = d
    end
  end
  check("W0001 on the term `axes` is a warning on its line",
    w0001 ~= nil and w0001.severity == vim.diagnostic.severity.WARN
      and vim.api.nvim_buf_get_lines(buf, w0001.lnum, w0001.lnum + 1, false)[1]:find("^term axes") ~= nil,
    w0001)

  -- Tree-sitter: the plugin started highlighting with the parser and the plugin's query.
  local ts_ok, tree = pcall(function()
    return vim.treesitter.get_parser(buf, "reward"):parse()[1]
  end)
  check("tree-sitter parses the file without errors", ts_ok and not tree:root():has_error(), tree)
  check("tree-sitter highlighting is on", vim.treesitter.highlighter.active[buf] ~= nil)
  local seen = {}
  if ts_ok then
    local query = vim.treesitter.get_query("reward", "highlights")
    for id, node in query:iter_captures(tree:root(), buf, 0, -1) do
      local row, col = node:range()
      seen[row .. ":" .. col] = query.captures[id]
    end
  end
  -- Line 7: `input grip: vec3 in vec3(1.0, ...) .. ... from observation[0:3]`.
  check("tree-sitter captures: `input` a keyword, `vec3` a type, `observation` a source",
    seen["6:0"] == "keyword" and seen["6:12"] == "type.builtin" and seen["6:69"] == "variable.builtin", seen)

  -- Lines (1-based) of the file: 7 grip, 8 achieved, 9 goal, 11 threshold, 12 weights, 14 d, 15 success.
  local lines = vim.api.nvim_buf_get_lines(buf, 0, -1, false)
  check("the lines are where the checks expect them",
    lines[7]:find("^input grip") and lines[9]:find("^input goal") and lines[14]:find("^let d = dist")
      and lines[18]:find("^term axes"), lines)

  text = hover_at(7, 7)
  check("hover on the input `grip` shows type, source and declared range",
    contains(text, "`vec3` (width 3)") and contains(text, "source: `observation[0:3]`")
      and contains(text, "declared range: `vec3(1.0, 0.3, 0.35) .. vec3(1.6, 1.2, 0.9)`"), text)
  text = hover_at(18, 29)
  check("hover on the built-in `abs` shows its signature", contains(text, "abs(x)"), text)
  text = hover_at(14, 4)
  check("hover on the let `d` shows its type and computed range",
    contains(text, "`scalar` (width 1)") and contains(text, "computed range: [0, "), text)

  -- Go to definition: `goal` in `dist(achieved,goal)` lands on the input `goal`.
  local col = lines[14]:find("goal", 1, true) - 1
  vim.api.nvim_win_set_cursor(0, { 14, col })
  vim.lsp.buf.definition()
  wait_for("the jump", function()
    return vim.api.nvim_win_get_cursor(0)[1] ~= 14
  end)
  check("go to definition of `goal` lands on `input goal`",
    vim.deep_equal(vim.api.nvim_win_get_cursor(0), { 9, 6 }), vim.api.nvim_win_get_cursor(0))

  -- References of `threshold` (its declaration and `success d < threshold`) in the quickfix list.
  vim.fn.setqflist({})
  vim.api.nvim_win_set_cursor(0, { 11, 8 })
  vim.lsp.buf.references({ includeDeclaration = true })
  wait_for("the quickfix list", function()
    return #vim.fn.getqflist() > 0
  end)
  local refs = {}
  for _, item in ipairs(vim.fn.getqflist()) do
    table.insert(refs, { item.lnum, item.col })
  end
  table.sort(refs, function(a, b)
    return a[1] < b[1]
  end)
  check("references of `threshold`: its declaration and its use",
    vim.deep_equal(refs, { { 11, 7 }, { 15, 13 } }), refs)
  vim.cmd("cclose")
  vim.api.nvim_set_current_buf(buf)

  -- Rename `d` to `distance`: the declaration and the use change in the buffer.
  vim.api.nvim_win_set_cursor(0, { 14, 4 })
  vim.lsp.buf.rename("distance")
  wait_for("the rename", function()
    return contains(buffer_text(buf), "let distance = ")
  end)
  lines = vim.api.nvim_buf_get_lines(buf, 0, -1, false)
  check("rename applied to the buffer",
    lines[14] == "let distance = dist(achieved,goal)" and lines[15] == "success distance < threshold",
    { lines[14], lines[15] })

  -- Formatting: the buffer becomes what `rewardc fmt` makes of it.
  local want = vim.fn.system({ rewardc_bin, "fmt", "-" }, buffer_text(buf) .. "\n")
  if vim.lsp.buf.format then
    vim.lsp.buf.format({ timeout_ms = TIMEOUT })
  else
    vim.lsp.buf.formatting_sync(nil, TIMEOUT)
  end
  check("formatting applied to the buffer is `rewardc fmt`",
    buffer_text(buf) .. "\n" == want and contains(want, "dist(achieved, goal)"),
    { got = buffer_text(buf), want = want })

  -- Completion after `tol`: the menu the client builds from the server's items.
  vim.api.nvim_buf_set_lines(buf, -1, -1, false, { "term standing = tol" })
  local last = vim.api.nvim_buf_line_count(buf)
  vim.api.nvim_win_set_cursor(0, { last, #"term standing = tol" })
  local params = vim.lsp.util.make_position_params()
  local responses = vim.lsp.buf_request_sync(buf, "textDocument/completion", params, TIMEOUT) or {}
  local menu = {}
  for _, response in pairs(responses) do
    for _, item in ipairs(vim.lsp.util.text_document_completion_list_to_complete_items(response.result or {}, "tol")) do
      table.insert(menu, item.word .. " " .. (item.menu or ""))
    end
  end
  check("completion after `tol` offers `tolerance` with its signature",
    #menu >= 1 and contains(menu[1], "tolerance") and contains(table.concat(menu, "\n"),
      "tolerance(x, lo, hi, margin = 0, sigmoid = gaussian, value_at_margin = 0.1)"), menu)
  vim.api.nvim_buf_set_lines(buf, last - 1, last, false, {})

  ---------------------------------------------------------------- editing
  -- A typo makes an error appear; fixing it clears it again.
  wait_for("no errors before the edit", function()
    for _, d in ipairs(vim.diagnostic.get(buf)) do
      if d.severity == vim.diagnostic.severity.ERROR then
        return false
      end
    end
    return true
  end)
  lines = vim.api.nvim_buf_get_lines(buf, 0, -1, false)
  local at
  for i, l in ipairs(lines) do
    if l:find("^term axes") then
      at = i
    end
  end
  local good = lines[at]
  vim.api.nvim_buf_set_lines(buf, at - 1, at, false, { (good:gsub("grip %- goal", "grip - gaol")) })
  local typo
  wait_for("the typo's error", function()
    for _, d in ipairs(vim.diagnostic.get(buf)) do
      if d.code == "E0003" then
        typo = d
        return true
      end
    end
    return false
  end)
  check("a typo typed into the buffer is reported where it is",
    typo ~= nil and typo.lnum == at - 1 and vim.api.nvim_buf_get_lines(buf, at - 1, at, false)[1]:sub(typo.col + 1, typo.end_col) == "gaol",
    typo)
  vim.api.nvim_buf_set_lines(buf, at - 1, at, false, { good })
  local cleared = wait_for("the error to clear", function()
    for _, d in ipairs(vim.diagnostic.get(buf)) do
      if d.severity == vim.diagnostic.severity.ERROR then
        return false
      end
    end
    return true
  end)
  check("fixing it clears the error, and the lints are back",
    cleared and vim.deep_equal(as_check_json(diagnostics_of(buf)), (function()
      local path = dir .. "/after_edit.reward"
      vim.fn.writefile(vim.api.nvim_buf_get_lines(buf, 0, -1, false), path)
      return check_json(path)
    end)()), as_check_json(diagnostics_of(buf)))
end)
