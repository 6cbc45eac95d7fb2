-- `#` starts a comment to the end of the line.
vim.bo.commentstring = "# %s"
vim.bo.comments = ":#"
