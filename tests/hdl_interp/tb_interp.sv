// tb_interp: one force-field interpolator (hdl/interp_bilinear.sv or hdl/interp_quadratic.sv,
// QUADRATIC) under Icarus. Streams the requests of REQUESTS ($readmemh, one a line:
// {tag[2:0], force[23:0], position[23:0]}) into the top as fast as req_ready_o lets it, and writes
// one line a result to RESULTS: "current clamped saturated tag latency", latency = clocks from the
// request's accepting edge to the edge that registers its result. Tables: +interp_bilinear_dir= /
// +interp_quadratic_dir= (the tops read them at time 0).
`timescale 1ns / 1ps
module tb_interp #(
  parameter int QUADRATIC = 0,
  parameter REQUESTS = "requests.memh",
  parameter RESULTS = "results.txt",
  parameter int N_REQUESTS = 1,
  parameter int MAX_LATENCY = 64
);
  localparam int TagBits = 3;

  logic clk = 1'b0;
  logic rst_n = 1'b0;
  logic req_valid = 1'b0;
  logic req_ready;
  logic [23:0] req_position = '0, req_force = '0;
  logic [TagBits-1:0] req_tag = '0;
  logic res_valid, res_clamped, res_saturated;
  logic [23:0] res_current;
  logic [TagBits-1:0] res_tag;
  logic busy, batch_done;
  logic [15:0] batch_clocks;
  logic [7:0] batch_requests, batch_clamps;

  logic [50:0] requests [N_REQUESTS];

  if (QUADRATIC != 0) begin : g_quadratic
    interp_quadratic u_dut (
      .clk_i            (clk),
      .rst_ni           (rst_n),
      .req_valid_i      (req_valid),
      .req_ready_o      (req_ready),
      .req_position_i   (req_position),
      .req_force_i      (req_force),
      .req_tag_i        (req_tag),
      .res_valid_o      (res_valid),
      .res_current_o    (res_current),
      .res_clamped_o    (res_clamped),
      .res_saturated_o  (res_saturated),
      .res_tag_o        (res_tag),
      .busy_o           (busy),
      .batch_done_o     (batch_done),
      .batch_clocks_o   (batch_clocks),
      .batch_requests_o (batch_requests),
      .batch_clamps_o   (batch_clamps)
    );
  end else begin : g_bilinear
    interp_bilinear u_dut (
      .clk_i            (clk),
      .rst_ni           (rst_n),
      .req_valid_i      (req_valid),
      .req_ready_o      (req_ready),
      .req_position_i   (req_position),
      .req_force_i      (req_force),
      .req_tag_i        (req_tag),
      .res_valid_o      (res_valid),
      .res_current_o    (res_current),
      .res_clamped_o    (res_clamped),
      .res_saturated_o  (res_saturated),
      .res_tag_o        (res_tag),
      .busy_o           (busy),
      .batch_done_o     (batch_done),
      .batch_clocks_o   (batch_clocks),
      .batch_requests_o (batch_requests),
      .batch_clamps_o   (batch_clamps)
    );
  end

  always #5 clk <= ~clk;

  // edges of the accepts not yet answered (results come in request order)
  longint accept_edge [$];
  longint edge_count = 0;
  int sent = 0, received = 0, fd;

  initial begin
    $readmemh(REQUESTS, requests);
    fd = $fopen(RESULTS, "w");
    if (fd == 0) begin
      $display("tb_interp: cannot write %s", RESULTS);
      $finish;
    end
    @(posedge clk);
    #1 rst_n = 1'b1;
    while (received < N_REQUESTS) begin
      // inputs for the next edge
      req_valid = sent < N_REQUESTS;
      if (sent < N_REQUESTS) begin
        {req_tag, req_force, req_position} = requests[sent];
      end
      #1;   // req_ready_o settles
      if (req_valid && req_ready) begin
        accept_edge.push_back(edge_count + 1);
        sent++;
      end
      @(posedge clk);
      edge_count++;
      #1;
      if (res_valid) begin
        $fdisplay(fd, "%0d %0d %0d %0d %0d", $signed(res_current), res_clamped, res_saturated, res_tag,
                  edge_count - accept_edge.pop_front());
        received++;
      end
      if (accept_edge.size() > 0 && edge_count - accept_edge[0] > MAX_LATENCY) begin
        $display("tb_interp: no result %0d clocks after accept %0d", MAX_LATENCY, received);
        $finish;
      end
    end
    $fclose(fd);
    $display("tb_interp: %0d requests in %0d clocks", N_REQUESTS, edge_count);
    $finish;
  end
endmodule
