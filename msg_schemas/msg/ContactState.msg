# The set of contacts a configuration is in (empty = free space).

ContactPair[] pairs
