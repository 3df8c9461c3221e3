"""Transport operators: the dense form-factor matrix (dense), the hierarchical links over a cluster tree
(hierarchical, tree) and their solve passes (link_solve), and the memory budget (memory)."""
