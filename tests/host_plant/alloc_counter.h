#pragma once

namespace amb_test {
void start_counting_allocations();
long stop_counting_allocations();  // allocations since start
}  // namespace amb_test
