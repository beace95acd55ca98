# Petoi's gaits on the Bittle model (docs/results/bittle.md, "Petoi's gaits played on the board"): each of the six
# gaits on each board, with that board's own table, played as its firmware plays it. 12 cells.
# python -m sweep robot=bittle controller=skill grid=skills seeds=5
name: skills
axes:
  controller:
    skill: [wkF, trF, crF, bk, trL, wkL]
  robot:
    board:
      name: [biboard, nyboard]
