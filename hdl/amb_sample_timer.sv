// amb_sample_timer: the controller's sample clock, one tick every SAMPLE_CLOCKS clocks
// (Ts = 50 us at 100 MHz = 5000 clocks, section VI-B).
//
//   count_q   0, 1, ..., SAMPLE_CLOCKS-1, 0, ... while enable_i is high; held at 0 while it is low
//   tick_o    high in the clock whose edge starts a sample: enable_i && count_q == 0, so the first
//             tick is the first clock edge after enable_i rises, then one every SAMPLE_CLOCKS
//
// Idle skip (for a bench that jumps over idle clocks, issue 6): an edge with skip_i high and
// idle_i high counts as 1 + s clocks for the timer, s = min(skip_clocks_i, skippable_o).
// skippable_o is the number of clocks that may be jumped at this edge without passing a tick:
// SAMPLE_CLOCKS - 1 - count_q when enabled, idle and not a tick clock, else 0. After the
// largest jump the next edge is a tick. Everything else in the controller holds its value in
// idle clocks, so a jump is exactly equivalent to the same number of single clocks.
module amb_sample_timer #(
  parameter int SAMPLE_CLOCKS = 5000,
  localparam int TimerBits = $clog2(SAMPLE_CLOCKS + 1)
) (
  input  logic                 clk_i,
  input  logic                 rst_ni,
  input  logic                 enable_i,
  input  logic                 idle_i,          // the controller has no work pending
  input  logic                 skip_i,
  input  logic [TimerBits-1:0] skip_clocks_i,
  output logic                 tick_o,
  output logic [TimerBits-1:0] count_o,
  output logic [TimerBits-1:0] skippable_o
);

  localparam logic [TimerBits:0] Period = (TimerBits + 1)'(SAMPLE_CLOCKS);
  localparam logic [TimerBits-1:0] Last = TimerBits'(SAMPLE_CLOCKS - 1);

  logic [TimerBits-1:0] count_q, count_d, jump;
  logic [TimerBits:0]   next;

  assign tick_o      = enable_i && (count_q == '0);
  assign skippable_o = (enable_i && idle_i && !tick_o) ? Last - count_q : '0;
  assign jump        = !skip_i ? '0 : (skip_clocks_i < skippable_o) ? skip_clocks_i : skippable_o;
  assign next        = {1'b0, count_q} + {1'b0, jump} + 1'b1;
  assign count_d     = !enable_i ? '0 : (next >= Period) ? '0 : next[TimerBits-1:0];

  always_ff @(posedge clk_i or negedge rst_ni) begin
    if (!rst_ni) begin
      count_q <= '0;
    end else begin
      count_q <= count_d;
    end
  end

  assign count_o = count_q;

endmodule
