# computed_torque gains tuned by scripts/tune (de, seed 0): OBF 0.000191725 on 10 s tracking
# record: computed_torque.json
fost_controller:
  ros__parameters:
    controller_type: computed_torque
    joint1:
      kp: 17697.931416090687
      ki: 12.41438970193973
      kd: 144.61448677517387
    joint2:
      kp: 71048.77627260091
      ki: 4.289656113052227
      kd: 202.3843482359474
    joint3:
      kp: 499100.9111462826
      ki: 1095.0395292334595
      kd: 859.4125719320381
