# foxglove_node's parameters that differ from their defaults (none: the shipped set is the defaults). Every parameter,
# with its default, unit and meaning, is in docs/PARAMETERS.md (`biped params foxglove_node`); values several nodes
# read go in shared.yaml. E.g.:
#   /foxglove_node:
#     ros__parameters:
#       NAME: VALUE
/foxglove_node:
  ros__parameters: {}
