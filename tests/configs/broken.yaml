default_file: ../../configs/small_cpu
batch_size: 0
