"""`tactcli pipeline`: run a study defined as data (pipelines/*.toml) and write its report."""
