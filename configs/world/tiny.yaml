# A world small enough for the test suite: two categories, one plan per split, smaller rooms.
name: tiny
seed: 0
categories: [bathroom, kitchen]
splits: {train: 1, val: 1, test: 1}
layout:
  room_scale: 0.8
episodes:
  min_distance: 2.0
