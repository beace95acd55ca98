# Petoi's own gaits (OpenCat skills) on the Bittle model, played as the chosen board plays them:
# sweep/trial/controllers/petoi_skill.py (the tables), opencat/gait.py (the board's pace, no easing, balance).
# python -m sweep robot=bittle controller=skill controller.skill=trF grid=none
name: skill
skill: trF           # wkF walk, trF trot, crF crawl, bk back, trL / wkL turn left: robot.board.name's own table
instinct: null       # path of an Instinct*.h or a Skill Composer export to read the skill from; null = the board's
