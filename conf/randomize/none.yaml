# @package perturb.randomize
# No domain randomisation: every trial has the perturb group's values. randomize=<preset> draws, per trial, the
# keys of the perturb group from the ranges in conf/randomize/<preset>.yaml (from the trial's seed).
{}
