"""The scenes: one set of named physical parameters per problem of the paper, mapped onto either
solver (`base`), their rules and refusals, and the registry of all scenes by name."""
