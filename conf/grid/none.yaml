# A single point: the config as it stands (set any key on the command line).
name: none
axes: {}
