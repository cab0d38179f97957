# Studio renders (generated galleries) for self-supervised training, built once into the
# dataset cache; batches drawn with replacement. robossl_photobot/renders.py.
name: photobot.renders
num_images: 240      # training renders
image_size: 64       # render height (and width unless width is set), px
width: null          # render width, px
batch_size: 16
val_images: 8        # held-out renders (render_seed + 1) for val/loss
render_seed: null    # null: the run seed
