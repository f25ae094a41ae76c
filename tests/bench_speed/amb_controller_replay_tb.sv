// amb_controller_replay_tb: the Icarus Verilog peer of the Verilated controller. Replays
// the ADC words a bench run recorded (hil_bench_speed --record DIR: one line a sample,
// {ch3, ch2, ch1, ch0} in 24 hex digits) into the same amb_controller HDL, and writes every DAC
// register write as "clock channel word" (clock 0 = the first tick edge, as the bench counts), so
// scripts/bench_speed.sh can compare the two simulators word for word and time them.
//
// Plusargs: +adc=FILE +dac=FILE +samples=N (+interp_bilinear_dir=DIR for the tables).
// Parameter PROG_PREFIX: the program image prefix (".../lanes1/prog_lane"; the engine appends
// "<lane>.memh"), given with iverilog -P. The states start at zero (dp_bram's zero fill), as after
// the wrapper's clear_states(); the references are zero (the disturbance scenario has none).
`timescale 1ns / 1ps
module amb_controller_replay_tb #(
  parameter PROG_PREFIX = "prog_lane",
  parameter int MAX_SAMPLES = 4096
);
  localparam int SampleClocks = amb_pkg::SampleClocks;
  localparam int Axes = amb_pkg::Axes;
  localparam int VarBits = amb_pkg::VariableBits;
  localparam int InstrBits = amb_pkg::InstructionBits;

  logic clk = 1'b0;
  logic rst_n = 1'b0;
  logic enable = 1'b0;
  logic [Axes*VarBits-1:0] adc = '0;
  logic [Axes*VarBits-1:0] dac;
  logic [Axes-1:0] dac_strobe;
  logic [Axes*VarBits-1:0] adc_mem [MAX_SAMPLES];

  // outputs of the controller that the replay does not look at (only the DAC is compared)
  /* verilator lint_off UNUSEDSIGNAL */
  logic        sample_done, conflict, quiescent, var_ready;
  logic [15:0] compute_clocks, adc_to_dac_clocks, mac_clocks;
  logic [31:0] sample_count, overrun_count, mac_saturation_count, interp_saturation_count;
  logic [31:0] interp_clamp_count, dac_missing_count;
  logic [12:0] skippable, sample_timer;
  logic [23:0] var_rdata;
  logic [InstrBits-1:0] prog_rdata;
  /* verilator lint_on UNUSEDSIGNAL */

  amb_controller #(
    .LANES            (1),
    .PROG_DEPTH       (amb_pkg::ControllerProgramDepth),
    .PROG_INIT_PREFIX (PROG_PREFIX),
    .INTERP_QUADRATIC (0)
  ) u_dut (
    .clk_i                     (clk),
    .rst_ni                    (rst_n),
    .enable_i                  (enable),
    .compensation_i            (1'b0),
    .adc_i                     (adc),
    .x_ref_i                   (96'd0),
    .dac_o                     (dac),
    .dac_strobe_o              (dac_strobe),
    .sample_done_o             (sample_done),
    .compute_clocks_o          (compute_clocks),
    .adc_to_dac_clocks_o       (adc_to_dac_clocks),
    .mac_clocks_o              (mac_clocks),
    .sample_count_o            (sample_count),
    .overrun_count_o           (overrun_count),
    .mac_saturation_count_o    (mac_saturation_count),
    .interp_saturation_count_o (interp_saturation_count),
    .interp_clamp_count_o      (interp_clamp_count),
    .dac_missing_count_o       (dac_missing_count),
    .conflict_o                (conflict),
    .quiescent_o               (quiescent),
    .skip_i                    (1'b0),
    .skip_clocks_i             (13'd0),
    .skippable_o               (skippable),
    .sample_timer_o            (sample_timer),
    .var_ready_o               (var_ready),
    .var_en_i                  (1'b0),
    .var_we_i                  (1'b0),
    .var_addr_i                (8'd0),
    .var_wdata_i               (24'd0),
    .var_rdata_o               (var_rdata),
    .prog_en_i                 (1'b0),
    .prog_we_i                 (1'b0),
    .prog_lane_i               (1'd0),
    .prog_addr_i               (12'd0),
    .prog_wdata_i              ({InstrBits{1'b0}}),   // sized: Icarus takes a bare '0 as one bit here
    .prog_rdata_o              (prog_rdata),
    .prog_swap_i               (1'b0),       // the image is bank 0, active after reset
    .prog_bank_o               (),
    .prog_swap_pending_o       (),
    .prog_swap_count_o         ()
  );

  always #5 clk <= ~clk;

  string adc_path, dac_path;
  int samples, fd, edge_count;

  initial begin
    if (!$value$plusargs("adc=%s", adc_path) || !$value$plusargs("dac=%s", dac_path) ||
        !$value$plusargs("samples=%d", samples)) begin
      $display("amb_controller_replay_tb: give +adc=FILE +dac=FILE +samples=N");
      $finish;
    end
    if (samples < 1 || samples > MAX_SAMPLES) begin
      $display("amb_controller_replay_tb: +samples=%0d outside 1..%0d", samples, MAX_SAMPLES);
      $finish;
    end
    $readmemh(adc_path, adc_mem, 0, samples - 1);
    fd = $fopen(dac_path, "w");
    if (fd == 0) begin
      $display("amb_controller_replay_tb: cannot write %s", dac_path);
      $finish;
    end
    // reset over two edges, as the wrapper's reset()
    @(posedge clk);
    #1 rst_n = 1'b1;
    @(posedge clk);
    #1 adc = adc_mem[0];
    enable = 1'b1;   // the next edge is the first tick: bench clock 0
    for (edge_count = 0; edge_count < samples * SampleClocks; edge_count++) begin
      @(posedge clk);
      #1;
      for (int j = 0; j < Axes; j++) begin
        if (dac_strobe[j]) begin
          $fdisplay(fd, "%0d %0d %0d", edge_count, j, $signed(dac[j*VarBits +: VarBits]));
        end
      end
      if ((edge_count + 1) % SampleClocks == 0 && (edge_count + 1) / SampleClocks < samples) begin
        adc = adc_mem[(edge_count + 1) / SampleClocks];
      end
    end
    $fclose(fd);
    $finish;
  end
endmodule
