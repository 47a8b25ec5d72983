# pid gains tuned by scripts/tune (de, seed 0): OBF 0.00338297 on 10 s tracking
# record: pid.json
fost_controller:
  ros__parameters:
    controller_type: pid
    joint1:
      kp: 4696.262618880535
      ki: 17963.568866621223
      kd: 18.9978819154762
      tf: 0.005840039361356369
    joint2:
      kp: 1994.9787642061324
      ki: 11127.855611823683
      kd: 0.009846366572325065
      tf: 0.03173575897161603
    joint3:
      kp: 19.174741490347802
      ki: 1639.0121362678353
      kd: 1.8811520880687487
      tf: 0.0010193243652357356
