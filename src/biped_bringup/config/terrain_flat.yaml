# Flat floor at z = 0 (the same as terrain_file: '').
type: flat
