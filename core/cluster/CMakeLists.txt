# (module cluster: filled in by its owner)
