// Icarus testbench of mac_engine (tests/hdl_mac/test_iverilog_sim.py drives it): programs from
// {PREFIX}<lane>.memh, stimulus from STIMULUS (x0 then u for each step, one 24-bit word a line).
// Prints, per step, "y k i word", "x k i word" and "c k run_clocks saturation_count conflict".
module tb_mac_engine #(
  parameter int LANES = 1,
  parameter PREFIX = "",
  parameter STIMULUS = "",
  parameter int N_STATES = 1,
  parameter int N_INPUTS = 0,
  parameter int N_OUTPUTS = 1,
  parameter int STEPS = 1
);
  localparam int LaneBits = (LANES > 1) ? $clog2(LANES) : 1;
  localparam int InstrBits = amb_pkg::InstructionBits;

  logic clk = 1'b0;
  logic rst_n = 1'b0;
  logic start = 1'b0;
  logic busy, done, conflict, bank, var_ready, out_valid;
  logic [15:0] run_clocks;
  logic [31:0] saturations;
  logic [5:0] out_index;
  logic [23:0] out_word, var_rdata;
  logic var_en = 1'b0, var_we = 1'b0;
  logic [7:0] var_addr = '0;
  logic [23:0] var_wdata = '0;
  logic [InstrBits-1:0] prog_rdata;
  logic [23:0] stimulus [4096];

  mac_engine #(
    .LANES              (LANES),
    .PROG_INIT_PREFIX   (PREFIX)
  ) dut (
    .clk_i              (clk),
    .rst_ni             (rst_n),
    .start_i            (start),
    .busy_o             (busy),
    .done_o             (done),
    .run_clocks_o       (run_clocks),
    .saturation_count_o (saturations),
    .conflict_o         (conflict),
    .bank_o             (bank),
    .out_valid_o        (out_valid),
    .out_index_o        (out_index),
    .out_word_o         (out_word),
    .var_ready_o        (var_ready),
    .var_en_i           (var_en),
    .var_we_i           (var_we),
    .var_addr_i         (var_addr),
    .var_wdata_i        (var_wdata),
    .var_rdata_o        (var_rdata),
    .prog_en_i          (1'b0),
    .prog_we_i          (1'b0),
    .prog_lane_i        ({LaneBits{1'b0}}),
    .prog_addr_i        (10'd0),
    .prog_wdata_i       ({InstrBits{1'b0}}),   // sized: Icarus takes a bare '0 as one bit here
    .prog_rdata_o       (prog_rdata)
  );

  always #5 clk = ~clk;

  task automatic write_var(input logic [7:0] address, input logic [23:0] word);
    @(negedge clk);
    var_en = 1'b1;
    var_we = 1'b1;
    var_addr = address;
    var_wdata = word;
    @(negedge clk);
    var_en = 1'b0;
    var_we = 1'b0;
  endtask

  task automatic read_var(input logic [7:0] address, output logic [23:0] word);
    @(negedge clk);
    var_en = 1'b1;
    var_addr = address;
    @(negedge clk);
    var_en = 1'b0;
    word = var_rdata;
  endtask

  initial begin : run
    logic [23:0] w;
    $readmemh(STIMULUS, stimulus);
    repeat (2) @(negedge clk);
    rst_n = 1'b1;
    for (int i = 0; i < N_STATES; i++) write_var(8'(i), stimulus[i]);
    for (int k = 0; k < STEPS; k++) begin
      for (int i = 0; i < N_INPUTS; i++) write_var(8'(8'h80 + i), stimulus[N_STATES + k * N_INPUTS + i]);
      @(negedge clk);
      start = 1'b1;
      @(negedge clk);
      start = 1'b0;
      while (!done) @(negedge clk);
      for (int i = 0; i < N_OUTPUTS; i++) begin
        read_var(8'(8'hC0 + i), w);
        $display("y %0d %0d %h", k, i, w);
      end
      for (int i = 0; i < N_STATES; i++) begin
        read_var(8'(i), w);
        $display("x %0d %0d %h", k, i, w);
      end
      $display("c %0d %0d %0d %0d", k, run_clocks, saturations, conflict);
    end
    $finish;
  end
endmodule
