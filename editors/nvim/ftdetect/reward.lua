-- `.reward` files are the `reward` filetype. Sourced by `:filetype on`
-- from every plugin directory on 'runtimepath' (Neovim 0.7 and later).
if vim.filetype and vim.filetype.add then
  vim.filetype.add({ extension = { reward = "reward" } })
end
vim.api.nvim_create_autocmd({ "BufRead", "BufNewFile" }, {
  pattern = "*.reward",
  command = "setfiletype reward",
})
