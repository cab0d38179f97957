# The PhotoBot studio (chapter 6): room, table, catalogue objects, posable mannequin and the
# Panda holding an RGB-D camera. The view-adjustment evaluators build their pairs from this
# node (two seeds of a preset; the robot's camera size and the reference camera come from
# each evaluator's `study`), so set `vary: true` for pairs that share only their subject.
name: photobot.studio
image_size: 128      # image height, px (width defaults to it)
width: null
random_state: 0      # the scene; the same seed gives the same scene
scene: null          # a preset of Fig 6.7 (mug_and_book, ...) or null for a random scene
emotion: null        # confident | happy | surprised (forces a person into random scenes)
fovy: 58.0           # vertical field of view, degrees
ik_samples: 32       # IK candidates per camera move: min(16, ik_samples), random-seed restarts
vary: false          # true: each seed also draws room size, lighting, table and clutter
