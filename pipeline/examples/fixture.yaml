# Four takes of the fixture performance (testdata/) with different options, 6 frames each,
# through track -> animate -> texture; tracking and animate in chunks of 3 frames.
#   mvcap run pipeline/examples/fixture.yaml --jobs 2
#   mvcap batch submit pipeline/examples/fixture.yaml --batch fixture-batch   # on Slurm
out: ../../fixture-runs
take: ../../testdata/performance
rig: ../../testdata/rig.yaml
template: ../../testdata/bodies/template.json
scan: ../../testdata/bodies/scan.ply
frames: 6
stages: [track, animate, texture]
track: { chunk_frames: 3, overlap_frames: 2, options: { no-overlays: "" } }
animate: { chunk_frames: 3 }
texture: { options: { atlas-size: 256, cameras: "cam00,cam01,cam02,cam03,cam04,cam05,cam06" } }
takes:
  - { name: t0 }
  - { name: t1, track: { options: { no-adapt-shape: "", failure-iou: 0.7 } } }
  - { name: t2, track: { options: { no-adapt-shape: "", no-backward-pass: "" } } }
  - { name: t3, track: { options: { no-adapt-shape: "" } }, animate: { options: { preserve-volume: "" } },
      texture: { options: { atlas-size: 128 } } }
