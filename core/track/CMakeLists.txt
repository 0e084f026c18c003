# (module track: filled in by its owner)
