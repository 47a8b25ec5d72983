# Life cycle of a simulated run, published by the plant (transient-local, latched).

uint8 RUNNING=0
uint8 FINISHED=1                # run duration reached
uint8 FAILED=2                  # plant diverged or another fatal error; see detail

std_msgs/Header header
uint8 state
uint64 steps                    # integration steps taken
float64 sim_time                # s
string detail
