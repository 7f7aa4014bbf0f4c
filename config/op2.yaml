# OP2: PSO with ATE fitness on TUM fr1_room (Kostusiak & Skrzypczynski 2019, Table 2).
d_e1_m: 0.042
gamma_o1: 0.916
d_e2_m: 0.012
gamma_o2: 0.855
tau_a: 0.0013
