# The quickstart world with twice the training plans: the first 6 training plans of each
# category of the default world, and the quickstart's own validation and test plans (a plan is
# identified by category, split and index, so those are the same plans, pose for pose).
name: quickstart_6
seed: 0
categories: [bathroom, bedroom, kitchen, living_room]
splits: {train: 6, val: 1, test: 1}
