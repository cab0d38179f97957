# Image prediction by horizon (sections 3.9.1, 3.10.2; Figs. 3.5, 3.14; Table 3.1): condition on
# num_condition frames (clean or corrupted), predict horizon frames; SE, RMSE, SSIM, PSNR.
ssm:
  prediction:
    name: ssm.prediction
    num_condition: 4
    horizon: 20
    weightings: null       # null: as configured; [heteroscedastic, homoscedastic]: both, one model
    max_batches: null      # held-out batches (null: all)
    num_strips: 2          # image strips per condition (PNG + TensorBoard)
    conditions:            # corruptions of the conditioning frames (frames index them)
      clean: []
      noise:
        - {kind: noise, level: 0.3, frames: [1]}
      occlusion:
        - {kind: occlusion, level: 0.3, frames: [3]}
      noise_occlusion:     # Fig. 3.5: image 2 noisy, image 4 obstructed
        - {kind: noise, level: 0.3, frames: [1]}
        - {kind: occlusion, level: 0.3, frames: [3]}
      dropped:
        - {kind: dropped, level: 1.0, frames: [1, 3]}
