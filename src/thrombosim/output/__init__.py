"""Results on disk: the output-folder policy, data files and figures."""
