# OP1: PSO with ATE fitness on TUM fr1_desk (Kostusiak & Skrzypczynski 2019, Table 2).
d_e1_m: 0.059
gamma_o1: 0.812
d_e2_m: 0.042
gamma_o2: 0.836
tau_a: 0.0021
