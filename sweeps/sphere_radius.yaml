# The paper's Fig. 18 and its conclusion ("the sphere radius and the image
# discretization largely affect results", section IV) as a measurement: the
# spherical mosaics' radius R (in photograph pixels; the camera's focal
# length is 500.6, its image 640 wide, so R/A runs 0.2 to 3.1) against the
# (theta, phi) grid's step on that sphere. Each cell scores the mosaic's
# round trip: four photographs of the first mosaic's station through the
# sphere and back (eval/object_metrics.h, SphereResampling), as the paper
# maps a regular grid to an image and back, and the free-form objects'
# textures from those mosaics: the model with its objects rendered against
# the truth from the stations' photographs (eval/figures.h,
# ScoreObjectTextures), their mean PSNR and SSIM. All reconstruction settings:
# the corridor is simulated once; the photographs' orientations are not
# refined (a photograph's own round trip does not depend on them).
envrecon_sweep: 1
name: sphere_radius
axes:
  sphere.radius_px: [125, 250, 500, 1000, 2000]
zip:
  - sphere.theta_step: [1, 2, 4]
    sphere.phi_step: [1, 2, 4]
set:
  texture.refine_orientations: false
metrics: [sphere.radius_over_image, sphere.round_trip_psnr_db, sphere.round_trip_rms, sphere.objects_texture_psnr_db, sphere.objects_texture_ssim]
time_limit_s: 900
