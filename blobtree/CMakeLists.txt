# module blobtree
