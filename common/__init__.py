"""Small pieces every package uses: YAML input files, typed configuration loading, statistics."""
