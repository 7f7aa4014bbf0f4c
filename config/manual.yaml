# The paper's manually chosen parameters (Kostusiak & Skrzypczynski 2019, Table 2).
d_e1_m: 0.03     # [m] RANSAC loop 1 initial inlier distance
gamma_o1: 0.80   # loop 1 required inliers / all matches
d_e2_m: 0.003    # [m] RANSAC loop 2 initial inlier distance
gamma_o2: 0.80   # loop 2 required inliers / loop-1 survivors
tau_a: 0.002     # AKAZE detector threshold
