# start: iostfpid delay run 1
fost_controller:
  ros__parameters:
    controller_type: iostfpid
    h: 0.001
    memory: 100
    alpha_integral: inside
    effort_limit: 200.0
    joint1:
      kp: 1130.8928924321474
      kd: 3.40766822300095
      kupd: 7.503748604351435
      kupi: 93.87049475269257
      mu: 1.0
      lambda: 1.0
    joint2:
      kp: 747.8383044504883
      kd: 2.5000610574903552
      kupd: 1.9244341509376093
      kupi: 17.859241559749545
      mu: 1.0
      lambda: 1.0
    joint3:
      kp: 678.3360988717478
      kd: 65.04077926182089
      kupd: 0.2609075642836265
      kupi: 4.454603555262326
      mu: 1.0
      lambda: 1.0
