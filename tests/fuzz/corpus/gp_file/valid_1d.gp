nmpc_gp 1
input_dim 1
points 3
signal_std 1
noise_std 0.1
length_scale_count 1
length_scales 1
input_mean 0
input_std 1
output_mean 0
output_std 1
max_jitter 0
data
0 0
1 1
2 0
end
