--- rewardc for Neovim: `rewardc lsp` for `reward` buffers, and the
--- tree-sitter highlights of editors/tree-sitter-reward when its parser is
--- installed (`parser/reward.so` on 'runtimepath').
---
---   require("rewardc").setup({ cmd = { "rewardc", "lsp" } })
---
--- Works with Neovim 0.7 (`vim.lsp.start_client`) and later (`vim.lsp.start`).
local M = {}

M.defaults = {
  --- The server command.
  cmd = { "rewardc", "lsp" },
  --- A buffer's workspace is the nearest directory above it holding one of
  --- these (else the buffer's own directory).
  root_markers = { ".git" },
  --- Highlight with tree-sitter when the parser is installed.
  treesitter = true,
  --- Passed to the client as they are.
  on_attach = nil,
  capabilities = nil,
}

local config = vim.deepcopy(M.defaults)
-- Neovim 0.7 only: one client per workspace directory, started by us.
local clients_by_root = {}

local function root_of(bufnr)
  local name = vim.api.nvim_buf_get_name(bufnr)
  local dir = vim.fn.fnamemodify(name, ":p:h")
  for _, marker in ipairs(config.root_markers) do
    local found = vim.fn.finddir(marker, dir .. ";")
    if found == "" then
      found = vim.fn.findfile(marker, dir .. ";")
    end
    if found ~= "" then
      return vim.fn.fnamemodify(found, ":p:h:h")
    end
  end
  return dir
end

local function client_config(root)
  return {
    name = "rewardc",
    cmd = config.cmd,
    root_dir = root,
    on_attach = config.on_attach,
    capabilities = config.capabilities or vim.lsp.protocol.make_client_capabilities(),
  }
end

--- Starts (or reuses) the server for `bufnr` and attaches the buffer; returns the client id.
function M.attach(bufnr)
  bufnr = (bufnr == nil or bufnr == 0) and vim.api.nvim_get_current_buf() or bufnr
  local root = root_of(bufnr)
  if vim.lsp.start then
    return vim.lsp.start(client_config(root), { bufnr = bufnr })
  end
  local id = clients_by_root[root]
  if id == nil or vim.lsp.get_client_by_id(id) == nil then
    id = vim.lsp.start_client(client_config(root))
    if id == nil then
      return nil
    end
    clients_by_root[root] = id
  end
  vim.lsp.buf_attach_client(bufnr, id)
  return id
end

-- Neovim 0.7 maps only some capture names to highlight groups; these are
-- the ones the highlights use that it does not know (0.8 and later link
-- every `@capture` group themselves).
local function map_captures_for_0_7()
  if vim.fn.has("nvim-0.8") == 1 then
    return
  end
  local ok, highlighter = pcall(require, "vim.treesitter.highlighter")
  if ok and highlighter.hl_map then
    rawset(highlighter.hl_map, "variable", "Identifier")
    rawset(highlighter.hl_map, "variable.builtin", "Special")
  end
end

--- Starts tree-sitter highlighting of `bufnr` if the `reward` parser is installed.
function M.highlight(bufnr)
  if #vim.api.nvim_get_runtime_file("parser/reward.so", false) == 0 then
    return false
  end
  if vim.treesitter.start then
    return pcall(vim.treesitter.start, bufnr, "reward")
  end
  local ok, parser = pcall(vim.treesitter.get_parser, bufnr, "reward")
  if not ok then
    return false
  end
  vim.treesitter.highlighter.new(parser)
  return true
end

--- Configures rewardc for every `reward` buffer, those open already included.
function M.setup(opts)
  config = vim.tbl_deep_extend("force", vim.deepcopy(M.defaults), opts or {})
  map_captures_for_0_7()
  local group = vim.api.nvim_create_augroup("rewardc", { clear = true })
  local function start(bufnr)
    M.attach(bufnr)
    if config.treesitter then
      M.highlight(bufnr)
    end
  end
  vim.api.nvim_create_autocmd("FileType", {
    group = group,
    pattern = "reward",
    callback = function(args)
      start(args.buf)
    end,
  })
  for _, bufnr in ipairs(vim.api.nvim_list_bufs()) do
    if vim.api.nvim_buf_is_loaded(bufnr) and vim.bo[bufnr].filetype == "reward" then
      start(bufnr)
    end
  end
end

return M
