# The best gains of the live runs (measure.py)
fost_controller:
  ros__parameters:
    controller_type: fostfpid
    h: 0.001
    memory: 100
    alpha_integral: inside
    effort_limit: 200.0
    joint1:
      kp: 988.1619755462771
      kd: 4.282925300319082
      kupd: 8.321419021228369
      kupi: 61.08807917190889
      mu: 0.9855314424197327
      lambda: 0.811153500591849
    joint2:
      kp: 903.5354457176634
      kd: 1.968327476561054
      kupd: 1.9758300219835856
      kupi: 10.82113988619773
      mu: 0.9241702298539879
      lambda: 0.6630762545687388
    joint3:
      kp: 533.1201562546295
      kd: 4.508553645647978
      kupd: 0.5723287050481506
      kupi: 8.585143935328851
      mu: 0.971575517723796
      lambda: 0.9495706132524915
