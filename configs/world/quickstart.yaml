# A small world for the quickstart: the first plans of each split of the default world, so its
# floor plans are exactly the default world's (a plan is identified by category, split and index).
name: quickstart
seed: 0
categories: [bathroom, bedroom, kitchen, living_room]
splits: {train: 3, val: 1, test: 1}
