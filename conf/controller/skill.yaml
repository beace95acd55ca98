# Petoi's own gaits (OpenCat skills) played on the model through its firmware board: sweep/trial/controllers/skill.py.
# python -m sweep robot=bittle controller=skill controller.skill=trF grid=none
name: skill
skill: trF           # wkF walk, trF trot, crF crawl (shipped: sweep/trial/skills/InstinctBittle_gaits.h, MIT, OpenCat)
instinct: null       # path of an Instinct*.h or a Skill Composer export to read the skill from; null = shipped
frame_rate_hz: 20.0  # frames/s: the firmware's gait loop rate is not in its source; wkF, trF, crF walk at 14-26 (docs/results/bittle.md)
posture_noise_deg: 2.0   # deg, +- uniform on each joint of the first frame, from the seed (bittlejuice: +-2.5 deg zero offsets)
