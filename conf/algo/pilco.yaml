# Deep PILCO (Gal et al. 2016 with the changes of Gamboa Higuera et al. 2018), tuned for the arena: grid moves
# with a sparse categorical reward (N_E = target). Continuous control: algo=pilco_control (a box action from
# wide starts, e.g. Pendulum) or algo=pilco_balance (discrete pushes near an equilibrium, e.g. CartPole).
# Every key, its default and its unit is a field of sim2real.agents.pilco.params.PilcoParams (docs/guide/pilco.md;
# the configuration reference); override any as algo.<key>=<value>.
defaults:
  - /schema/algo/pilco@_here_
  - _self_

name: pilco
